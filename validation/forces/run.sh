#!/usr/bin/env bash
# Gravity and Brownian motion against their textbook kernels
# (docs/model.md section 10), each alone in still gas, then the three
# mechanisms together at the paper's baseline with lognormal sizes. The
# expected counts come from kernels.py, written from the sources and not
# from sootpath's code. PASS when |mean - expected| <= 3 standard errors
# (settling and Brownian points); the combined points are reported.
# Usage: validation/forces/run.sh [--update] [--seeds-scale F]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
update="" scale=1
while [ $# -gt 0 ]; do
    case "$1" in
        --update) update=1; shift ;;
        --seeds-scale) scale="$2"; shift 2 ;;
        *) echo "usage: $0 [--update] [--seeds-scale F]" >&2; exit 2 ;;
    esac
done
source "$root/validation/bin.sh"
sootpath_bin "$root"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
case_file="$root/cases/paper/baseline.toml"
seeds() { python3 -c "import math; print(max(1, math.ceil($1 * $scale)))"; }

# point name, seed count, then the --set overrides of the point
run_point() {
    local name="$1" n="$2"; shift 2
    for s in $(seq 1 "$n"); do
        "$bin" run "$case_file" --out "$work/$name-$s" --seed "$s" --quiet "$@" > /dev/null
    done
}

still=(--set 'motion.model="still"')
ghosts=(--set collision.ghost=true --set 'particles.placement="poisson"')
# Every contact merges: the absorbing pairs of the coagulation kernels.
absorbing=(--set collision.hamaker_j=1e-12)
down=(--set 'forces.gravity_m_s2=[0.0, 0.0, -9.81]')

start=$(date +%s)
run_point settle-a "$(seeds 4)" "${still[@]}" "${ghosts[@]}" "${down[@]}" \
    --set particles.count=20000 --set particles.diameter_m=4e-6 \
    --set 'particles.second={ count = 20000, diameter_m = 8e-6 }' \
    --set run.dt_s=1e-3 --set run.end_time_s=0.05 --set output.interval_s=0.01
run_point settle-b "$(seeds 4)" "${still[@]}" "${ghosts[@]}" \
    --set 'forces.gravity_m_s2=[9.81, 0.0, 0.0]' --set gas.temperature_k=773.15 \
    --set particles.count=15000 --set particles.diameter_m=3e-6 \
    --set 'particles.second={ count = 25000, diameter_m = 7e-6 }' \
    --set run.dt_s=1e-3 --set run.end_time_s=0.05 --set output.interval_s=0.01
run_point settle-equal 1 "${still[@]}" "${ghosts[@]}" "${down[@]}" \
    --set particles.count=40000 --set run.dt_s=1e-3 --set run.end_time_s=0.05 \
    --set output.interval_s=0.01
run_point brown-a "$(seeds 6)" "${still[@]}" "${absorbing[@]}" --set forces.brownian=true \
    --set particles.count=50000 --set particles.diameter_m=2e-6 --set domain.edge_m=5e-4 \
    --set run.dt_s=1e-4 --set run.end_time_s=0.05 --set output.interval_s=0.0025
run_point brown-b "$(seeds 6)" "${still[@]}" "${absorbing[@]}" --set forces.brownian=true \
    --set gas.temperature_k=773.15 --set particles.count=40000 --set particles.diameter_m=3e-6 \
    --set domain.edge_m=5e-4 --set run.dt_s=1e-4 --set run.end_time_s=0.05 \
    --set output.interval_s=0.0025
lognormal=(--set 'particles.size_distribution="lognormal"' --set particles.geometric_std=1.4
           "${absorbing[@]}" --set run.dt_s=1e-4 --set run.end_time_s=0.01
           --set output.interval_s=0.001)
n_combo="$(seeds 3)"
run_point combo-turbulence "$n_combo" --set 'motion.model="correlated"' "${lognormal[@]}"
run_point combo-gravity "$n_combo" "${still[@]}" "${down[@]}" "${lognormal[@]}"
run_point combo-brownian "$n_combo" "${still[@]}" --set forces.brownian=true "${lognormal[@]}"
run_point combo-all "$n_combo" --set 'motion.model="correlated"' "${down[@]}" \
    --set forces.brownian=true "${lognormal[@]}"
elapsed=$(( $(date +%s) - start ))

python3 "$here/tabulate.py" "$work" "$elapsed" "$scale" > "$work/table.md"
cat "$work/table.md"
if [ -n "$update" ]; then
    {
        echo "# validation/forces results"
        echo
        echo "Written by \`validation/forces/run.sh --update\` on $(date -u +%Y-%m-%d); README.md explains it."
        echo
        cat "$work/table.md"
    } > "$here/results.md"
    echo "wrote $here/results.md"
fi
grep -q FAIL "$work/table.md" && exit 1 || exit 0
