#!/usr/bin/env bash
# Prints measured against kinetic-theory collision rates for `trajectory` and
# `stochastic` detection at two volume fractions. Tolerance: 3/sqrt(collisions).
# Usage: validation/kinetic-theory/run.sh   (from the repository root)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --quiet
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
printf '%-11s %-6s %10s %12s %12s %8s %8s %s\n' mode phi collisions measured theory ratio tol verdict
for phi in 0.005 0.03; do
  # box edge for this volume fraction: 20000 spheres of 10 um
  edge=$(python3 -c "import math; print((20000*math.pi/6*1e-15/$phi)**(1/3))")
  for mode in trajectory stochastic; do
    target/release/sootpath run validation/kinetic-theory/case.toml --out "$out/$mode-$phi" --quiet \
      --set domain.edge_m="$edge" --set collision.detection="\"$mode\""
    python3 - "$out/$mode-$phi/summary.json" "$mode" "$phi" <<'PY'
import json, math, sys
s = json.load(open(sys.argv[1])); mode, phi = sys.argv[2], float(sys.argv[3])
c = s["case"]; n = c["particles"]["count"] / c["domain"]["edge_m"] ** 3
d = c["particles"]["diameter_m"]; sigma = c["motion"]["velocity_std_m_s"]
# Excluded volume: the swept-sphere gas has Enskog's g_0; the stochastic model
# draws partners as points anywhere in the cell, so its exact limit has g_0 = 1.
g0 = (1 - phi / 2) / (1 - phi) ** 3 if mode == "trajectory" else 1.0
theory = 0.5 * n * n * math.pi * d * d * 4 * sigma / math.sqrt(math.pi) * g0
measured = s["frequencies"]["f_c_per_m3_s"]; count = s["counts"]["collisions"]
tol = 3 / math.sqrt(count); ratio = measured / theory
print(f"{mode:<11} {phi:<6} {count:>10} {measured:12.4e} {theory:12.4e} {ratio:8.4f} {tol:8.4f} {'PASS' if abs(ratio - 1) <= tol else 'FAIL'} (g0 = {g0:.4f})")
PY
  done
done
