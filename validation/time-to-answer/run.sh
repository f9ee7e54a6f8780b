#!/usr/bin/env bash
# How long a correlated-model f_c at the baseline takes to a given precision,
# by two routes, and why the routes differ (README.md here):
#   A. one long run stopped at 10,000 collisions (dt = 2e-3 s and 1e-3 s),
#      timed in alternation;
#   B. a sweep of seeds of 0.1 s each (dt = 2e-3 s) with
#      target_relative_ci = 0.0196, the precision 10,000 Poisson counts give,
#      timed once;
#   C. the scatter between field realisations: SEEDS seeds of 0.9 s at
#      dt = 2e-3 s and 1e-3 s (also the long-run check of dt convergence).
# Usage: validation/time-to-answer/run.sh [--update] [--repeats N] [--seeds N]
# (about 4 minutes on 2 idle cores; --update writes results.md here).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
update="" repeats=3 seeds=6
while [ $# -gt 0 ]; do
    case "$1" in
        --update) update=1; shift ;;
        --repeats) repeats="$2"; shift 2 ;;
        --seeds) seeds="$2"; shift 2 ;;
        *) echo "usage: $0 [--update] [--repeats N] [--seeds N]" >&2; exit 2 ;;
    esac
done
source "$root/validation/bin.sh"
sootpath_bin "$root"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
base="$root/cases/paper/baseline.toml"
t0=$(date +%s)
correlated=(--set 'motion.model="correlated"' --set output.write_events=false)

# A: wall time of one run to 10,000 collisions, the two steps alternating.
: > "$work/a.txt"
for r in $(seq 1 "$repeats"); do
    for dt in 2e-3 1e-3; do
        out="$work/a-$dt-$r"
        /usr/bin/time -f "%e %U" -o "$work/time" "$bin" run "$base" --out "$out" --quiet "${correlated[@]}" \
            --set "run.dt_s=$dt" --set run.end_time_s=2.0 --set output.interval_s=2e-2 \
            --set run.stop_at_collisions=10000 > /dev/null 2>&1
        echo "$dt $r $(cat "$work/time") $out" >> "$work/a.txt"
    done
done

# B: seeds of 0.1 s until the pooled f_c interval is +-1.96 %.
cat > "$work/seeds.toml" <<TOML
base = "$base"
name = "seeds"
set = ['motion.model="correlated"', "run.dt_s=2e-3", "run.end_time_s=0.1", "output.interval_s=0.02", "output.write_events=false"]
replicates = 2
target_relative_ci = 0.0196
max_replicates = 100
mode = "product"
[vary]
"particles.diameter_m" = [5e-6]
TOML
/usr/bin/time -f "%e %U" -o "$work/time-b" "$bin" sweep "$work/seeds.toml" --out "$work/b" --quiet > /dev/null

# C: long runs, one seed after another, two at a time on one thread each.
for seed in $(seq 1 "$seeds"); do
    for dt in 2e-3 1e-3; do
        "$bin" run "$base" --out "$work/c-$dt-$seed" --quiet --threads 1 "${correlated[@]}" \
            --set "run.dt_s=$dt" --set run.end_time_s=0.9 --set output.interval_s=0.1 \
            --set "run.seed=$seed" > /dev/null 2>&1 &
    done
    wait
done

python3 "$here/table.py" "$work" "$(( $(date +%s) - t0 ))" "$repeats" "$seeds" > "$work/results.md"
cat "$work/results.md"
[ -z "$update" ] || cp "$work/results.md" "$here/results.md"
