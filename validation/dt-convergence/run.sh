#!/usr/bin/env bash
# dt convergence of what users read (docs/model.md section 5, "Step length"):
# collisions, agglomerations and f_a/f_c at dt and dt/2, at the paper's
# baseline (correlated inertial, correlated tracers, langevin) and at 3 um,
# 500 C, 4 m/s (correlated and langevin), each over a ladder of halved steps
# up to the largest step the model allows. Each dt runs its own seeds, so the
# two means of a comparison are independent; PASS when they differ by at most
# 2 standard errors of the difference (about 95 %).
# Usage: validation/dt-convergence/run.sh [--update] [--seeds N] [--from K]
#   --seeds N  seeds per dt (default 4); --from K  points K on only (their
#   seeds as in a full run; --update then appends to results.md);
#   --update also writes results.md.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
update="" seeds=4 first=0
while [ $# -gt 0 ]; do
    case "$1" in
        --update) update=1; shift ;;
        --seeds) seeds="$2"; shift 2 ;;
        --from) first="$2"; shift 2 ;;
        *) echo "usage: $0 [--update] [--seeds N] [--from K]" >&2; exit 2 ;;
    esac
done
source "$root/validation/bin.sh"
sootpath_bin "$root"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
python3 "$here/dt_convergence.py" "$bin" "$root/cases/paper/baseline.toml" "$work" "$seeds" "$first" \
    > "$work/results.md"
cat "$work/results.md"
if [ -n "$update" ]; then
    if [ "$first" -gt 0 ]; then
        cat "$work/results.md" >> "$here/results.md"
    else
        cp "$work/results.md" "$here/results.md"
    fi
fi
grep -q "FAIL" "$work/results.md" && exit 1 || exit 0
