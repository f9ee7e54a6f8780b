#!/usr/bin/env bash
# Fully developed turbulent (or, below Re 2300, laminar) pipe flow in
# OpenFOAM v1912: D = 0.12 m, air, 5-degree wedge around the x axis, short
# cyclic slab driven at a fixed bulk velocity (meanVelocityForce).
#
#   cases/openfoam/run.sh --velocity V --temperature-k T --out DIR
#
# Writes the case into DIR, runs blockMesh, simpleFoam and foamToVTK, checks
# the result and writes DIR/result.json. Exit status 0 only if all checks pass.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
velocity="" temperature="" out=""
usage() { echo "usage: $0 --velocity V_m_per_s --temperature-k T_K --out DIR" >&2; exit 2; }
while [ $# -gt 0 ]; do
    case "$1" in
        --velocity) velocity="${2:-}"; shift 2 ;;
        --temperature-k) temperature="${2:-}"; shift 2 ;;
        --out) out="${2:-}"; shift 2 ;;
        -h|--help) usage ;;
        *) echo "run.sh: unknown argument '$1'" >&2; usage ;;
    esac
done
[ -n "$velocity" ] && [ -n "$temperature" ] && [ -n "$out" ] || usage

export WM_PROJECT_DIR="${WM_PROJECT_DIR:-/usr/share/openfoam}"
for prog in blockMesh simpleFoam foamToVTK python3; do
    command -v "$prog" >/dev/null || { echo "run.sh: '$prog' not found on PATH (apt-get install -y openfoam)" >&2; exit 3; }
done
if [ -e "$out" ] && [ -n "$(ls -A "$out" 2>/dev/null)" ]; then
    echo "run.sh: $out exists and is not empty; remove it first (cases/openfoam/clean.sh $out)" >&2
    exit 2
fi
mkdir -p "$out"
out="$(cd "$out" && pwd)"

regime="$(python3 "$here/case.py" setup --velocity "$velocity" --temperature-k "$temperature" \
    --template "$here/template" --out "$out")"
if [ "$regime" = laminar ]; then
    cat >&2 <<MSG
########################################################################
# LAMINAR: Re = $(python3 -c "import json;print(round(json.load(open('$out/case.json'))['reynolds'],1))") < 2300 at v = $velocity m/s, T = $temperature K.
# The flow is solved laminar (simulationType laminar): there is NO k and
# NO epsilon in this result; the friction factor is checked against 64/Re.
########################################################################
MSG
fi

cd "$out"
blockMesh > log.blockMesh 2>&1 || { echo "run.sh: blockMesh failed, see $out/log.blockMesh" >&2; exit 1; }
simpleFoam > log.simpleFoam 2>&1 || { echo "run.sh: simpleFoam failed, see $out/log.simpleFoam" >&2; exit 1; }
if [ "$regime" = laminar ]; then fields='(U p C V)'; else fields='(k epsilon U nut p C V)'; fi
foamToVTK -latestTime -no-point-data -fields "$fields" > log.foamToVTK 2>&1 \
    || { echo "run.sh: foamToVTK failed, see $out/log.foamToVTK" >&2; exit 1; }
python3 "$here/case.py" check --out "$out"
echo "wrote $out/result.json"
