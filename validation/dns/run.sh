#!/usr/bin/env bash
# `motion.model = "dns"` (docs/dns.md): the paper's baseline gas at grid N
# (default 64, the box then 132 eta), spun up for 10 k/eps into a field file,
# then ghost tracers in it:
#   field    the field file read independently (field.py): spectrum beside
#            Pope's model spectrum, dissipation over the forcing's power,
#            derivative skewness, isotropy of the components
#   tracers  2e5 ghost tracers of 100 um (R = 0.17 eta), Poisson placement,
#            dt = 1e-3 s (0.05 tau_eta) for 0.5 s: counted contacts against
#            Saffman-Turner at the field's own dissipation
# --update writes results-N.md next to this script (results.md sums them up).
# Usage: validation/dns/run.sh [--update] [--grid N] [--tracer-time T]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
update="" grid=64 t_end=0.5 count=200000
while [ $# -gt 0 ]; do
    case "$1" in
        --update) update=1; shift ;;
        --grid) grid="$2"; shift 2 ;;
        --tracer-time) t_end="$2"; shift 2 ;;
        --count) count="$2"; shift 2 ;;
        *) echo "usage: $0 [--update] [--grid N] [--tracer-time T] [--count N]" >&2; exit 2 ;;
    esac
done
source "$root/validation/bin.sh"
sootpath_bin "$root"
work="${DNS_WORK:-$(mktemp -d)}"
mkdir -p "$work"
start=$(date +%s)
"$bin" run "$root/cases/paper/baseline.toml" --out "$work/tracers-$grid" --force --quiet \
    --set 'motion.model="dns"' --set "motion.dns.grid=$grid" \
    --set "motion.dns.field_file=\"$work/field-$grid.dns\"" --set motion.tracer=true \
    --set collision.ghost=true --set 'particles.placement="poisson"' \
    --set "particles.count=$count" --set particles.diameter_m=1e-4 --set domain.edge_m=0.1 \
    --set run.dt_s=1e-3 --set "run.end_time_s=$t_end" --set output.interval_s=0.05 \
    --set output.write_events=false
elapsed=$(( $(date +%s) - start ))
{
    echo "# dns validation: grid $grid^3, baseline gas ($(date -u +%Y-%m-%d), ${elapsed} s on this machine)"
    echo
    echo "Command: validation/dns/run.sh --grid $grid --tracer-time $t_end --count $count"
    echo
    echo "## The field"
    echo
    (cd "$here" && python3 field.py "$work/field-$grid.dns")
    echo
    echo "## Ghost tracers against Saffman-Turner"
    echo
    python3 - "$work/tracers-$grid/summary.json" <<'PY'
import json, math, sys
s = json.load(open(sys.argv[1]))
d, c = s["dns"], s["case"]
n = c["particles"]["count"]
R = c["particles"]["diameter_m"]
V, t = d["edge_m"] ** 3, s["run"]["end_time_s"]
nu = s["gas"]["kinematic_viscosity_m2_s"]
counted = s["counts"]["ghost_contacts"]
# Saffman-Turner: Gamma = (8 pi / 15)^1/2 R^3 (eps/nu)^1/2, like pairs n(n-1)/2.
gst = math.sqrt(8 * math.pi / 15) * R**3 * math.sqrt(d["epsilon_m2_s3"] / nu)
expected = 0.5 * n * (n - 1) * gst * t / V
gamma = counted * V / (0.5 * n * (n - 1) * t)
print("| quantity | value |\n|---|---|")
print(f"| tracers, R / eta | {n}, {R / d['kolmogorov_length_m']:.3f} |")
print(f"| contacts counted (95 % interval) | {counted} ({s['counts']['ghost_contacts_ci95'][0]:.0f}-{s['counts']['ghost_contacts_ci95'][1]:.0f}) |")
print(f"| Saffman-Turner at the field's eps | {expected:.1f} |")
print(f"| Gamma counted, m^3/s | {gamma:.4e} |")
print(f"| Gamma / Gamma_ST | {counted / expected:.3f} +- {math.sqrt(counted) / expected:.3f} (1 sigma, Poisson) |")
PY
} > "$work/results-$grid.md"
cat "$work/results-$grid.md"
if [ -n "$update" ]; then cp "$work/results-$grid.md" "$here/results-$grid.md"; fi
