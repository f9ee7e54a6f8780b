#!/usr/bin/env bash
# Remove a run directory made by cases/openfoam/run.sh.
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: $0 DIR" >&2; exit 2; }
dir="$1"
[ -e "$dir" ] || { echo "clean.sh: $dir does not exist" >&2; exit 0; }
# An empty directory (a run that failed before writing anything) just goes.
if [ -d "$dir" ] && [ -z "$(ls -A "$dir")" ]; then rmdir -- "$dir"; echo "removed $dir"; exit 0; fi
# Refuse to delete anything that does not look like a run directory.
[ -f "$dir/case.json" ] && [ -f "$dir/system/controlDict" ] \
    || { echo "clean.sh: $dir is not a cases/openfoam run directory (no case.json/system/controlDict); not removing" >&2; exit 1; }
rm -rf -- "$dir"
echo "removed $dir"
