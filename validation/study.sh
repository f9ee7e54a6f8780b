# Shared start of the validation studies that run sweeps (sourced by
# model-choice/run.sh and paper-trends/run.sh from the repository root).
# study_start DEFAULT_OUT "$@" reads the arguments [--update] [OUT_DIR],
# and sets update (1 with --update), out, threads ($THREADS, default all
# cores) and bin (validation/bin.sh).
source validation/bin.sh
study_start() {
  local default_out=$1
  shift
  update=""
  if [[ ${1:-} == --update ]]; then update=1; shift; fi
  if [[ $# -gt 1 || ${1:-} == -* ]]; then
    echo "usage: $0 [--update] [OUT_DIR]" >&2
    exit 2
  fi
  out=${1:-$default_out}
  threads=${THREADS:-$(nproc)}
  sootpath_bin "$PWD"
}
