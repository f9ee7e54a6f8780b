#!/usr/bin/env bash
# A time average of the dns field's statistics (docs/dns.md section 7): M
# snapshots of one stationary flow, each the field at the end of a spin-up of
# its own length S_i = 5 + 5 i/(M-1) k/eps (i = 0..M-1; the case's k/eps,
# 0.437 s for the baseline gas), the same seed and grid as run.sh and
# kernel.sh, so the same trajectory sampled at t = S_i k/eps across the
# second half of the default 10 k/eps spin-up (its stationary window); the
# last one is then their field-N.dns, and where $DNS_WORK holds that file
# the table says whether the two are the same bit for bit.
# field.py over all of them prints each one's k, dissipation, derivative
# skewness and component energies, their means with 95 % t-intervals, and
# the mean spectrum beside Pope's model. Each spin-up runs from t = 0, so the
# cost is 7.5 M k/eps of spin-up, 3/4 M spin-ups of 10 k/eps. Tables: field-avg-N.md (with
# --update next to this script).
# Usage: validation/dns/snapshots.sh [--update] [--grid N] [--snapshots M] [--threads N]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
update="" grid=32 snaps=6 threads=()
while [ $# -gt 0 ]; do
    case "$1" in
        --update) update=1; shift ;;
        --grid) grid="$2"; shift 2 ;;
        --snapshots) snaps="$2"; shift 2 ;;
        --threads) threads=(--threads "$2"); shift 2 ;;
        *) echo "usage: $0 [--update] [--grid N] [--snapshots M] [--threads N]" >&2; exit 2 ;;
    esac
done
[ "$snaps" -ge 2 ] || { echo "--snapshots: at least 2" >&2; exit 2; }
source "$root/validation/bin.sh"
sootpath_bin "$root"
work="${DNS_WORK:-$(mktemp -d)}"
out="$work/snapshots-$grid"
mkdir -p "$out"
files=()
: > "$out/times.txt"
for i in $(seq 0 $((snaps - 1))); do
    s=$(python3 -c "print(f'{5 + 5 * $i / ($snaps - 1):.6g}')")
    f="$out/field-$grid-s$s.dns"
    files+=("$f")
    [ -f "$f" ] && continue
    # A run of one step with a few ghost tracers: what spins the field up and writes it.
    t0=$(date +%s)
    nice -n 10 "$bin" run "$root/cases/paper/baseline.toml" --out "$out/run" --force --quiet ${threads[@]+"${threads[@]}"} \
        --set 'motion.model="dns"' --set "motion.dns.grid=$grid" --set "motion.dns.spin_up_eddy_times=$s" \
        --set "motion.dns.field_file=\"$f\"" --set motion.tracer=true --set collision.ghost=true \
        --set 'particles.placement="poisson"' --set particles.count=100 --set particles.diameter_m=1e-4 \
        --set domain.edge_m=0.1 --set run.dt_s=1e-3 --set run.end_time_s=1e-3 --set output.write_events=false \
        2>"$out/run.log" || { echo "spin-up $s failed:" >&2; cat "$out/run.log" >&2; exit 1; }
    echo "spin-up $s k/eps: $(( $(date +%s) - t0 )) s" | tee -a "$out/times.txt"
done
{
    echo "# dns field, time-averaged: grid $grid^3, baseline gas, $snaps snapshots ($(date -u +%Y-%m-%d))"
    echo
    echo "Command: validation/dns/snapshots.sh --grid $grid --snapshots $snaps (spin-ups: $(paste -sd ';' "$out/times.txt" | sed 's/;/; /g'))"
    echo
    last="${files[$((snaps - 1))]}"
    if [ -f "$work/field-$grid.dns" ]; then
        if cmp -s "$last" "$work/field-$grid.dns"; then
            echo "The last snapshot is \$DNS_WORK/field-$grid.dns bit for bit (the field of run.sh and kernel.sh)."
        else
            echo "The last snapshot differs from \$DNS_WORK/field-$grid.dns (another binary or setup spun that one up)."
        fi
        echo
    fi
    (cd "$here" && python3 field.py "${files[@]}")
} > "$out/field-avg-$grid.md"
cat "$out/field-avg-$grid.md"
if [ -n "$update" ]; then cp "$out/field-avg-$grid.md" "$here/"; fi
