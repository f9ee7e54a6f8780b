#!/usr/bin/env bash
# Validation of the OpenFOAM pipe case and of the `openfoam` turbulence source.
#
#   validation/openfoam-pipe/run.sh [--particles N] [--end-time S] [--keep DIR]
#                                   [--out DIR | --update]
#
# 1. cases/openfoam/run.sh for v = 0.5, 1, 2, 3 m/s at 293.15 K and
#    v = 2 m/s at 773.15 K; friction factor against Blasius (must be within
#    10 %), centreline k and epsilon against the Fluent estimate.
# 2. sootpath run cases/paper/baseline.toml at each point (validation/bin.sh), with
#    turbulence.source = "analytic" and = "openfoam" (centreline sample), for
#    the Stokes numbers and f_c, f_a/f_c.
# Writes results.csv, results.md and a plot (results.png with matplotlib,
# else results.svg) into --out DIR (default out/openfoam-pipe/ under the
# repository root) and prints where; only --update writes them next to this
# script, replacing the committed tables. Exit status 1 if a check fails.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
particles="" end_time="" keep="" report="$root/out/openfoam-pipe" update=""
while [ $# -gt 0 ]; do
    case "$1" in
        --particles) particles="$2"; shift 2 ;;
        --end-time) end_time="$2"; shift 2 ;;
        --keep) keep="$2"; shift 2 ;;
        --out) report="$2"; shift 2 ;;
        --update) update=1; shift ;;
        *) echo "usage: $0 [--particles N] [--end-time S] [--keep DIR] [--out DIR | --update]" >&2; exit 2 ;;
    esac
done
[ -n "$update" ] && report="$here"
mkdir -p "$report"
export WM_PROJECT_DIR="${WM_PROJECT_DIR:-/usr/share/openfoam}"
source "$root/validation/bin.sh"
sootpath_bin "$root"
if [ -n "$keep" ]; then work="$keep"; mkdir -p "$work"; else work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT; fi

extra=()
[ -n "$particles" ] && extra+=(--set "particles.count=$particles")
[ -n "$end_time" ] && extra+=(--set "run.end_time_s=$end_time")

points="0.5:293.15 1:293.15 2:293.15 3:293.15 2:773.15"
list=()
for p in $points; do
    v="${p%%:*}" t="${p##*:}"
    name="pipe_v${v}_T${t}"
    echo "== OpenFOAM v = $v m/s, T = $t K"
    rm -rf "${work:?}/$name"
    "$root/cases/openfoam/run.sh" --velocity "$v" --temperature-k "$t" --out "$work/$name"
    vtm="$(python3 -c "import json,sys;print(json.load(open(sys.argv[1]))['vtm'])" "$work/$name/result.json")"
    for src in analytic openfoam; do
        out="$work/sootpath_${name}_$src"
        rm -rf "$out"
        set_src=(--set "turbulence.source=\"$src\"")
        [ "$src" = openfoam ] && set_src+=(--set "turbulence.file=\"$vtm\"" --set 'turbulence.sample="radial"' --set 'turbulence.r_over_r=0.0')
        echo "== sootpath, $src turbulence"
        (cd "$root" && "$bin" run cases/paper/baseline.toml --out "$out" \
            --set "gas.velocity_m_s=$v" --set "gas.temperature_k=$t" "${set_src[@]}" ${extra[@]+"${extra[@]}"})
    done
    list+=("$work/$name")
done
status=0
python3 "$here/report.py" --work "$work" --out "$report" \
    --note "sootpath: cases/paper/baseline.toml${particles:+, particles.count=$particles}${end_time:+, run.end_time_s=$end_time}" \
    "${list[@]}" || status=$?
echo "wrote results.csv, results.md and the plot into $report"
if [ -z "$update" ]; then
    echo "(the committed tables in validation/openfoam-pipe/ are unchanged; --update replaces them)"
fi
exit "$status"
