#!/usr/bin/env bash
# The `correlated` motion model against its exact limits (docs/correlated.md
# section 6), over many seeds (one field realisation per seed):
#   ghost-tracers  N = 1e5 ghost tracers of 5 um, Poisson placement, 5e-3 s,
#                  against Saffman-Turner (184.3 per run)
#   baseline       the paper's baseline (merging, no-overlap placement) with
#                  motion.model = "correlated", against Saffman-Turner with
#                  g0 (4.65 per run); it must have no friction collision
#   drift          field off, a_b frozen at (2, 0, 0) m/s^2, ghosts, 2.5e4 +
#                  2.5e4 particles of 5 and 9 um: n1 n2 V pi R^2 |dtau a| t
#                  (37.6 per run)
#   drift-equal    the same with 5e4 particles of 5 um: none
# Prints the table (point, seeds, mean, standard error, expected, ratio,
# tolerance, verdict); PASS when |mean - expected| <= 3 standard errors.
# The seeds for the tolerances of docs/correlated.md (3.6 %, 7 %) are the
# defaults; --seeds-scale F runs F times as many of each (e.g. 0.4 to fit about
# 8 minutes on 2 cores). --update also writes results.md next to this script.
# Usage: validation/saffman-turner/run.sh [--update] [--seeds-scale F]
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
common=(--set 'motion.model="correlated"' --set output.write_events=false --quiet)
seeds() { python3 -c "import math; print(max(1, math.ceil($1 * $scale)))"; }

# point name, seed count, then the --set overrides of the point
run_point() {
    local name="$1" n="$2"; shift 2
    for s in $(seq 1 "$n"); do
        "$bin" run "$case_file" --out "$work/$name-$s" --seed "$s" "${common[@]}" "$@"
    done
}

start=$(date +%s)
run_point ghost-tracers "$(seeds 100)" --set motion.tracer=true --set collision.ghost=true \
    --set particles.count=100000 --set 'particles.placement="poisson"' \
    --set run.dt_s=5e-5 --set run.end_time_s=5e-3
run_point baseline "$(seeds 400)"
drift=(--set motion.field_scale=0 --set 'motion.box_acceleration_m_s2=[2.0, 0.0, 0.0]'
       --set collision.ghost=true --set 'particles.placement="poisson"' --set run.dt_s=5e-5)
run_point drift "$(seeds 20)" "${drift[@]}" --set particles.count=25000 \
    --set particles.second.count=25000 --set particles.second.diameter_m=9e-6
run_point drift-equal 1 "${drift[@]}"
elapsed=$(( $(date +%s) - start ))

python3 - "$work" "$elapsed" "$scale" > "$work/table.md" <<'PY'
import glob, json, math, os, sys
work, elapsed, scale = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])

def runs(name):
    return [json.load(open(f)) for f in sorted(glob.glob(f"{work}/{name}-[0-9]*/summary.json"))]

def tau(s, d, a):
    # tau_p = rho d^2 C_c / (18 mu f) (docs/model.md section 3) at the terminal slip tau_p |a|.
    g, rho = s["gas"], s["case"]["particles"]["density_kg_m3"]
    kn = 2 * g["mean_free_path_m"] / d
    cc = 1 + kn * (1.257 + 0.4 * math.exp(-1.1 / kn))
    t = rho * d * d * cc / (18 * g["dynamic_viscosity_pa_s"])
    re = t * a * d / g["kinematic_viscosity_m2_s"]
    return t / (1 + 0.15 * re ** 0.687)

def drift_expected(s):
    c = s["case"]
    p, a = c["particles"], c["motion"]["box_acceleration_m_s2"][0]
    d1, d2 = p["diameter_m"], p.get("second", {"diameter_m": p["diameter_m"]})["diameter_m"]
    n2 = p.get("second", {"count": 0})["count"]
    v, t = c["domain"]["edge_m"] ** 3, s["run"]["end_time_s"]
    r = 0.5 * (d1 + d2)
    return p["count"] * n2 / v * math.pi * r * r * abs(tau(s, d2, a) - tau(s, d1, a)) * a * t

rows, notes = [], []
for name, expected in [
    ("ghost-tracers", lambda s: s["theory"]["saffman_turner_collisions"]),
    ("baseline", lambda s: s["theory"]["saffman_turner_collisions"]),
    ("drift", drift_expected),
    ("drift-equal", drift_expected),
]:
    rs = runs(name)
    x = [r["counts"]["collisions"] for r in rs]
    n = len(x)
    mean = sum(x) / n
    se = math.sqrt(sum((v - mean) ** 2 for v in x) / (n - 1) / n) if n > 1 else 0.0
    exp = expected(rs[0])
    if exp == 0:
        ratio, tol = float("nan"), float("nan")
        verdict = "PASS" if mean == 0 else "FAIL"
    else:
        ratio, tol = mean / exp, 3 * se / exp
        verdict = "PASS" if abs(mean - exp) <= 3 * se else "FAIL"
    rows.append(f"| {name} | {n} | {mean:.3f} | {se:.3f} | {exp:.3f} | {ratio:.4f} | {tol:.4f} | {verdict} |")
    if name == "baseline":
        friction = sum(r["counts"]["friction_collisions"] for r in rs)
        notes.append(f"baseline: {friction} friction collisions in {n} runs; "
                     f"{sum(x)} collisions, all agglomerations: {friction == 0}")
    if name in ("ghost-tracers", "baseline"):
        f = rs[0]["motion"]["field"]
        notes.append(f"{name}: field of seed 1: {f['modes']} modes, <A_ij A_ij> nu/eps = "
                     f"{f['gradient_variance_ratio']:.6f}, rms |u_f| = {f['rms_velocity_m_s']:.4e} m/s, "
                     f"rms |a_b| = {f['box_acceleration_rms_m_s2']:.4e} m/s^2; kinetic theory would give "
                     f"{rs[0]['theory']['kinetic_collisions']:.4g} per run")
print("| point | seeds | mean collisions per run | standard error | expected | ratio | tolerance (3 SE / expected) | verdict |")
print("|---|---|---|---|---|---|---|---|")
print("\n".join(rows))
print()
for line in notes:
    print(f"- {line}")
print(f"- seeds scale {scale}; {elapsed} s of wall time on {os.cpu_count()} cores")
PY
cat "$work/table.md"
if [ -n "$update" ]; then
    {
        echo "# validation/saffman-turner results"
        echo
        echo "Written by \`validation/saffman-turner/run.sh --update\` on $(date -u +%Y-%m-%d); README.md explains it."
        echo
        cat "$work/table.md"
    } > "$here/results.md"
    echo "wrote $here/results.md"
fi
grep -q FAIL "$work/table.md" && exit 1 || exit 0
