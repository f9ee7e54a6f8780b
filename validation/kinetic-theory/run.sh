#!/usr/bin/env bash
# Measured against kinetic-theory collision rates for `trajectory` and
# `stochastic` detection at two volume fractions. Tolerance: 3/sqrt(collisions).
# Usage (from anywhere): validation/kinetic-theory/run.sh [--update]
#   prints the table; --update also writes it into this folder's README.md
#   (between the table markers), so the committed table is always the script's.
set -euo pipefail
cd "$(dirname "$0")/../.."
update=false
case "${1:-}" in
  --update) update=true ;;
  "") ;;
  *) echo "usage: $0 [--update]" >&2; exit 2 ;;
esac
source validation/bin.sh
sootpath_bin "$PWD"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for phi in 0.005 0.03; do
  # box edge for this volume fraction: 20000 spheres of 10 um
  edge=$(python3 -c "import math; print((20000*math.pi/6*1e-15/$phi)**(1/3))")
  for mode in trajectory stochastic; do
    "$bin" run validation/kinetic-theory/case.toml --out "$out/$mode-$phi" --quiet \
      --set domain.edge_m="$edge" --set collision.detection="\"$mode\""
  done
done
python3 - "$out" "$update" <<'PY'
import datetime, json, math, re, subprocess, sys
out, update = sys.argv[1], sys.argv[2] == "true"
rows = ["| mode | phi | g_0 | collisions | measured (m^-3 s^-1) | theory (m^-3 s^-1) | measured / theory | tolerance | verdict |",
        "|---|---|---|---|---|---|---|---|---|"]
failed = False
for phi in ("0.005", "0.03"):
    for mode in ("trajectory", "stochastic"):
        s = json.load(open(f"{out}/{mode}-{phi}/summary.json"))
        c = s["case"]; p = float(phi)
        n = c["particles"]["count"] / c["domain"]["edge_m"] ** 3
        d = c["particles"]["diameter_m"]; sigma = c["motion"]["velocity_std_m_s"]
        # Excluded volume: the swept-sphere gas has Enskog's g_0; the stochastic
        # model draws partners as points anywhere in the cell, so its exact
        # limit has g_0 = 1.
        g0 = (1 - p / 2) / (1 - p) ** 3 if mode == "trajectory" else 1.0
        theory = 0.5 * n * n * math.pi * d * d * 4 * sigma / math.sqrt(math.pi) * g0
        measured = s["frequencies"]["f_c_per_m3_s"]; count = s["counts"]["collisions"]
        tol = 3 / math.sqrt(count); ratio = measured / theory
        ok = abs(ratio - 1) <= tol
        failed |= not ok
        rows.append(f"| {mode} | {phi} | {g0:.4f} | {count} | {measured:.4e} | {theory:.4e} | {ratio:.4f} | {tol:.4f} | {'PASS' if ok else 'FAIL'} |")
commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
table = "\n".join(rows)
how = "validation/kinetic-theory/run.sh --update" if update else "validation/kinetic-theory/run.sh"
stamp = f"Measured by `{how}` on {datetime.date.today()} at commit {commit}:"
print(stamp); print(); print(table)
if update:
    path = "validation/kinetic-theory/README.md"
    text = open(path).read()
    block = f"<!-- table:start (written by run.sh --update) -->\n{stamp}\n\n{table}\n<!-- table:end -->"
    new, k = re.subn(r"<!-- table:start.*?<!-- table:end -->", lambda m: block, text, flags=re.S)
    if k != 1:
        sys.exit(f"{path}: no table markers to replace")
    open(path, "w").write(new)
    print(f"\nwrote {path}")
sys.exit(1 if failed else 0)
PY
