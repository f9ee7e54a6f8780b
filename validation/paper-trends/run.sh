#!/usr/bin/env bash
# Reproduces the paper's trends (docs/model.md section 8, last bullet) in all three
# detection modes, with the analytic (Fluent) turbulence and with the paper's
# own Table 1 k and epsilon, and under the correlated motion model (analytic
# turbulence), and writes the side-by-side table trends.md.
# Usage: validation/paper-trends/run.sh [--update] [OUT_DIR]
#   (from anywhere; default OUT_DIR out/paper-trends). The sweeps and trends.md
#   go into OUT_DIR; only --update also replaces the committed
#   validation/paper-trends/trends.md.
# Resumes: finished runs in OUT_DIR are kept (delete OUT_DIR to start over).
set -euo pipefail
cd "$(dirname "$0")/../.."
source validation/study.sh
study_start out/paper-trends "$@"
start=$(date +%s)
# events.csv is not needed here and, with Table 1's turbulence, runs to tens of MB a run.
common=(--threads "$threads" --quiet --set output.write_events=false)
for det in trajectory stochastic paper; do
  t0=$(date +%s)
  "$bin" sweep cases/paper/paper.toml --out "$out/analytic-$det" "${common[@]}" --set collision.detection="$det"
  echo "analytic-$det: $(( $(date +%s) - t0 )) s"
  t0=$(date +%s)
  # Table 1's u' of 1-13 m/s moves particles up to ~60 um in the paper's 5e-6 s step;
  # the trajectory broad phase then degenerates to all pairs, so trajectory and paper
  # detection run at dt = 5e-7 s (contacts are exact either way; stochastic keeps 5e-6 s).
  # They are ten times dearer, so they run one replicate a point (stochastic: two).
  dt=()
  if [[ $det != stochastic ]]; then dt=(--set run.dt_s=5e-7 --replicates 1); fi
  "$bin" sweep validation/paper-trends/given.toml --out "$out/given-$det" "${common[@]}" \
    --set collision.detection="$det" "${dt[@]}"
  echo "given-$det: $(( $(date +%s) - t0 )) s"
done
# The correlated motion model, analytic turbulence only (see compare.py).
t0=$(date +%s)
"$bin" sweep cases/paper/paper.toml --out "$out/analytic-correlated" "${common[@]}" --set motion.model=correlated
echo "analytic-correlated: $(( $(date +%s) - t0 )) s"
wall=$(( $(date +%s) - start ))
echo "whole reproduction: $wall s on $threads threads"
mkdir -p "$out"
python3 validation/paper-trends/compare.py "$out" "$wall" > "$out/trends.md"
if [[ -n $update ]]; then
  cp "$out/trends.md" validation/paper-trends/trends.md
  echo "wrote $out/trends.md and replaced validation/paper-trends/trends.md"
else
  echo "wrote $out/trends.md (the committed validation/paper-trends/trends.md is unchanged; --update replaces it)"
fi
