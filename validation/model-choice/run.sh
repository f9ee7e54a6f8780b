#!/usr/bin/env bash
# The model-choice study (docs/correlated.md section 7): cases/paper/paper.toml's
# points under three turbulence models,
#   (a) independent `langevin` + `trajectory` detection (the paper's implied assumption),
#   (b) `correlated` + `trajectory`,
#   (c) `langevin` + `stochastic` + collision.partner_correlation = "sommerfeld",
# then the table model_choice.md and the SVG figures (with PNG copies where
# rsvg-convert is installed) from every run's summary.json.
# Usage: validation/model-choice/run.sh [--update] [OUT_DIR]
#   (from anywhere; default OUT_DIR out/model-choice). Seeds per point:
#   REPLICATES_A, REPLICATES_B, REPLICATES_C (defaults 2, 10, 2: (b) has a few
#   collisions a run at the baseline, so its counts are pooled over seeds).
#   Only --update also replaces the committed validation/model-choice/model_choice.md
#   and figures/.
# Resumes: finished runs in OUT_DIR are kept (delete OUT_DIR to start over).
# Needs only python3's standard library.
set -euo pipefail
cd "$(dirname "$0")/../.."
source validation/study.sh
study_start out/model-choice "$@"
ra=${REPLICATES_A:-2}
rb=${REPLICATES_B:-10}
rc=${REPLICATES_C:-2}
# Extra --set options for every sweep (e.g. a tiny check: EXTRA="--set particles.count=2000").
read -r -a extra <<< "${EXTRA:-}"
common=(--threads "$threads" --quiet --set output.write_events=false "${extra[@]}")
start=$(date +%s)
sweep() {
  local name=$1 reps=$2
  shift 2
  local t0
  t0=$(date +%s)
  "$bin" sweep cases/paper/paper.toml --out "$out/$name" "${common[@]}" --replicates "$reps" "$@"
  echo "$name ($reps seeds a point): $(( $(date +%s) - t0 )) s"
}
sweep a-langevin "$ra" --set motion.model=langevin --set collision.detection=trajectory
sweep c-sommerfeld "$rc" --set motion.model=langevin --set collision.detection=stochastic \
  --set collision.partner_correlation=sommerfeld
sweep b-correlated "$rb" --set motion.model=correlated --set collision.detection=trajectory
wall=$(( $(date +%s) - start ))
load=$(cut -d' ' -f1-3 /proc/loadavg)
echo "whole study: $wall s on $threads threads (load average $load)"
python3 validation/model-choice/tabulate.py "$out" --wall "$wall" --threads "$threads" --load "$load"
if [[ -n $update ]]; then
  cp "$out/model_choice.md" validation/model-choice/model_choice.md
  rm -rf validation/model-choice/figures
  cp -r "$out/figures" validation/model-choice/figures
  echo "wrote $out/model_choice.md and $out/figures/, and replaced the committed copies"
else
  echo "wrote $out/model_choice.md and $out/figures/ (committed copies unchanged; --update replaces them)"
fi
