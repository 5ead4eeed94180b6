# Sourced by the result scripts: simulated sequences cached on disk, regenerated whenever the
# simulator or the command changes.
#
#   simulate_cached DIR VIKD_SIMULATE [vikd_simulate flags...]
#
# DIR is reused only when DIR/.simulator holds the key of this simulator binary (its SHA-1) and
# these flags; otherwise the sequence is simulated again with --overwrite and the key written.
# So a table is never measured on a sequence an older simulator made.
simulate_cached() {
  local dir=$1 sim=$2
  shift 2
  local key
  key="$(sha1sum "$sim" | cut -c1-12) $*"
  if [ -f "$dir/imu.csv" ] && [ "$(cat "$dir/.simulator" 2>/dev/null)" = "$key" ]; then
    return 0
  fi
  "$sim" "$@" --overwrite --out="$dir" >/dev/null
  echo "$key" >"$dir/.simulator"
}
