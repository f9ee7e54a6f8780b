# Sourced by every validation script: sootpath_bin ROOT sets `bin` to the
# sootpath binary the script runs. SOOTPATH_BIN names one explicitly;
# otherwise the release build of the checkout at ROOT is brought up to date
# (cargo build --release, quick when nothing changed, so a table is never
# measured with a stale binary) and taken from $CARGO_TARGET_DIR (default
# ROOT/target).
sootpath_bin() {
  local root=$1
  if [[ -n ${SOOTPATH_BIN:-} ]]; then
    bin=$SOOTPATH_BIN
  else
    (cd "$root" && cargo build --release --quiet)
    local target=${CARGO_TARGET_DIR:-$root/target}
    [[ $target == /* ]] || target=$root/$target
    bin=$target/release/sootpath
  fi
  if [[ ! -x $bin ]]; then
    echo "error: no sootpath binary at $bin (SOOTPATH_BIN or the release build)" >&2
    exit 1
  fi
}
