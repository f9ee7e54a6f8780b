#!/usr/bin/env bash
# Regenerate the reference exports in tests/data/openfoam/ from real runs of
# cases/openfoam/run.sh (OpenFOAM v1912, Debian package `openfoam`).
#
#   tests/data/openfoam/regenerate.sh
#
# For each run it keeps: result.json (its vtm/vtu paths made relative to the
# run folder), the .vtm index and internal.vtu exactly as foamToVTK wrote them
# (the boundary .vtp files the .vtm also names are left out to keep it small),
# and OpenFOAM's own ascii fields C, V, k, epsilon, U of the final time
# (foam/), which the tests use as an independent reference.
# For pipe_v2_T293.15 it also keeps the same solution exported as ascii XML,
# legacy ascii, legacy binary, and the pipeWall boundary patch (.vtp).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
run_sh="$here/../../../cases/openfoam/run.sh"
export WM_PROJECT_DIR="${WM_PROJECT_DIR:-/usr/share/openfoam}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

for spec in "0.5 293.15" "2 293.15" "3 293.15" "2 773.15" "0.15 293.15"; do
    set -- $spec
    name="pipe_v${1}_T${2}"
    "$run_sh" --velocity "$1" --temperature-k "$2" --out "$work/$name"
    rm -rf "$here/$name"
    mkdir -p "$here/$name/VTK"
    vtm="$(ls "$work/$name"/VTK/*.vtm)"
    stem="$(basename "$vtm" .vtm)"
    cp "$vtm" "$here/$name/VTK/"
    mkdir -p "$here/$name/VTK/$stem"
    cp "$work/$name/VTK/$stem/internal.vtu" "$here/$name/VTK/$stem/"
    latest="${stem##*_}"
    mkdir -p "$here/$name/foam"
    for f in C V k epsilon U; do
        [ -f "$work/$name/$latest/$f" ] && cp "$work/$name/$latest/$f" "$here/$name/foam/"
    done
    python3 - "$work/$name/result.json" "$here/$name/result.json" "$work/$name" <<'PY'
import json, os, sys
src, dst, run = sys.argv[1:]
d = json.load(open(src))
for key in ("vtm", "vtu"):
    if d.get(key):
        d[key] = os.path.relpath(d[key], run)
json.dump(d, open(dst, "w"), indent=2)
PY
    if [ "$name" = pipe_v2_T293.15 ]; then
        fields='(k epsilon U nut p C V)'
        (cd "$work/$name"
         mkdir -p "$here/$name/legacy-ascii" "$here/$name/legacy-binary" "$here/$name/xml-ascii/$stem" "$here/$name/boundary"
         cp "VTK/$stem/boundary/pipeWall.vtp" "$here/$name/boundary/"
         foamToVTK -latestTime -no-point-data -no-boundary -fields "$fields" -legacy -ascii > log.legacy-ascii 2>&1
         cp "VTK/$stem.vtk" "$here/$name/legacy-ascii/"
         foamToVTK -latestTime -no-point-data -no-boundary -fields "$fields" -legacy > log.legacy-binary 2>&1
         cp "VTK/$stem.vtk" "$here/$name/legacy-binary/"
         foamToVTK -latestTime -no-point-data -no-boundary -fields "$fields" -ascii > log.xml-ascii 2>&1
         cp "VTK/$stem.vtm" "$here/$name/xml-ascii/"
         cp "VTK/$stem/internal.vtu" "$here/$name/xml-ascii/$stem/")
    fi
done
dpkg-query -W openfoam 2>/dev/null || true   # package version used
du -sh "$here"
