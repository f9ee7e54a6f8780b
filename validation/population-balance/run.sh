#!/usr/bin/env bash
# The Smoluchowski population balance with the Saffman-Turner kernel against
# long correlated runs of the paper's baseline (README.md): SEEDS runs of
# END s of gas time at run.dt_s = DT, output every INTERVAL s, then pbe.py
# integrates the balance for their initial state and writes results.md.
# Usage: validation/population-balance/run.sh [--update] [OUT_DIR]
#   (from anywhere; default OUT_DIR out/population-balance). Environment:
#   SEEDS (20), CONTROL_SEEDS (8: the same without the box acceleration),
#   DT (5e-4), END (1.0), INTERVAL (5e-3), THREADS (all cores; one run per
#   core). Resumes: seeds whose run directory has a summary.json
#   are kept (delete OUT_DIR to start over; change DT or END in a new one).
#   Only --update also replaces the committed results.md. numpy and scipy
#   are installed by pip into OUT_DIR/venv.
set -euo pipefail
cd "$(dirname "$0")/../.."
source validation/study.sh
study_start out/population-balance "$@"
seeds=${SEEDS:-20}
control_seeds=${CONTROL_SEEDS:-8}
dt=${DT:-5e-4}
end=${END:-1.0}
interval=${INTERVAL:-5e-3}
mkdir -p "$out/runs"
if [[ ! -x $out/venv/bin/python ]]; then
  python3 -m venv "$out/venv"
  "$out/venv/bin/pip" install --quiet numpy scipy
fi
start=$(date +%s)
# run_seed SET SEED [--set ...]: one seed into OUT_DIR/SET/seed-SEED, unless done.
run_seed() {
  local set=$1 s=$2
  shift 2
  local dir="$out/$set/seed-$s"
  [[ -f $dir/summary.json ]] && return 0
  "$bin" run cases/paper/baseline.toml --out "$dir" --force --seed "$s" --threads 1 --quiet \
    --set motion.model=correlated --set run.dt_s="$dt" --set run.end_time_s="$end" \
    --set output.interval_s="$interval" --set output.write_events=false "$@" 2> "$dir.log" \
    || { cat "$dir.log" >&2; return 1; }
}
export -f run_seed
export bin out dt end interval
mkdir -p "$out/runs-no-box-acceleration"
seq 1 "$seeds" | xargs -P "$threads" -I{} bash -c 'run_seed runs {}'
wall=$(( $(date +%s) - start ))
# The control: the same without the box acceleration a_b, which drives
# grown (larger tau_p) particles through the primary ones (docs/correlated.md
# section 4), a collision mechanism the Saffman-Turner kernel does not hold.
start=$(date +%s)
seq 1 "$control_seeds" | xargs -P "$threads" -I{} bash -c \
  'run_seed runs-no-box-acceleration {} --set motion.box_acceleration=false'
control_wall=$(( $(date +%s) - start ))
command="validation/population-balance/run.sh (SEEDS=$seeds CONTROL_SEEDS=$control_seeds DT=$dt END=$end INTERVAL=$interval)"
status=0
{
  echo "# validation/population-balance results"
  echo
  echo "Written by \`$command\` on $(date -u +%Y-%m-%d); README.md explains it."
  echo
  echo "## The correlated baseline"
  echo
  "$out/venv/bin/python" validation/population-balance/pbe.py "$out/runs" "$wall" || status=$?
  echo
  echo "## Control: the same without the box acceleration (motion.box_acceleration = false)"
  echo
  "$out/venv/bin/python" validation/population-balance/pbe.py "$out/runs-no-box-acceleration" "$control_wall" \
    || status=$?
} > "$out/results.md"
cat "$out/results.md"
if [[ -n $update ]]; then
  cp "$out/results.md" validation/population-balance/results.md
  echo "wrote $out/results.md and replaced validation/population-balance/results.md"
fi
exit $status
