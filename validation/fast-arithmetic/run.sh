#!/usr/bin/env bash
# Whether a change of last bits (the four-lane x^0.687, exp_m1 and sin/cos of
# docs/performance.md) leaves what users read unchanged: the paper's baseline
# under `langevin` and under `correlated`, SEEDS seeds each, run by two
# binaries; prints each binary's mean collisions, agglomerations and
# f_a/f_c with their standard errors, and the difference in standard errors.
# Usage (from anywhere): validation/fast-arithmetic/run.sh OLD_BINARY NEW_BINARY
# Environment: SEEDS (default 8).
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OLD_BINARY NEW_BINARY" >&2; exit 2; }
old=$(realpath "$1"); new=$(realpath "$2")
cd "$(dirname "$0")/../.."
seeds=${SEEDS:-8}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for model in langevin correlated; do
  for seed in $(seq 1 "$seeds"); do
    for b in old new; do
      bin=$old; [ $b = new ] && bin=$new
      "$bin" run cases/paper/baseline.toml --seed "$seed" --set motion.model="\"$model\"" \
        --set output.write_events=false --out "$out/$model-$b-$seed" --quiet >/dev/null
    done
  done
done
python3 - "$out" "$seeds" <<'PY'
import json, math, sys
out, seeds = sys.argv[1], int(sys.argv[2])
def stats(v):
    m = sum(v) / len(v)
    se = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1) / len(v))
    return m, se
print(f"| model | quantity | old (mean +- SE) | new (mean +- SE) | runs alike | difference / SE |")
print("|---|---|---|---|---|---|")
for model in ["langevin", "correlated"]:
    rows = {b: [json.load(open(f"{out}/{model}-{b}-{s}/summary.json"))["counts"] for s in range(1, seeds + 1)] for b in ["old", "new"]}
    for q in ["collisions", "agglomerations", "f_a/f_c"]:
        def val(c):
            return c["agglomerations"] / c["collisions"] if q == "f_a/f_c" else c[q]
        o = [val(c) for c in rows["old"]]
        n = [val(c) for c in rows["new"]]
        (mo, so), (mn, sn) = stats(o), stats(n)
        alike = sum(a == b for a, b in zip(o, n))
        z = (mn - mo) / math.hypot(so, sn) if so + sn > 0 else 0.0
        print(f"| {model} | {q} | {mo:.4g} +- {so:.2g} | {mn:.4g} +- {sn:.2g} | {alike}/{seeds} | {z:+.2f} |")
PY
