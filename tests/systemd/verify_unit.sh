#!/bin/sh
# Installs the build into a temporary root (DESTDIR) and runs `systemd-analyze verify` on the
# unit as installed there, so that its ExecStart must exist in that root. Fails on any warning
# about the unit (systemd-analyze only warns, exit 0, for e.g. an unknown key).
# Usage: verify_unit.sh BUILD_DIR INSTALL_PREFIX
set -eu
build=$1
prefix=$2
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze not installed (Debian package 'systemd')"
  exit 77
fi
root=$(mktemp -d "${TMPDIR:-/tmp}/terraind-unit.XXXXXX")
trap 'rm -rf "$root"' EXIT
DESTDIR=$root cmake --install "$build" >/dev/null
unit=$prefix/lib/systemd/system/terraind.service
test -f "$root$unit" || { echo "FAIL: $unit not installed"; exit 1; }
for f in "$prefix/bin/terraind" "$prefix/lib/sysusers.d/terraind.conf" \
         "$prefix/lib/tmpfiles.d/terraind.conf"; do
  test -e "$root$f" || { echo "FAIL: $f not installed"; exit 1; }
done
want="ExecStart=$prefix/bin/terraind run --config "
grep -q "^$want" "$root$unit" || { echo "FAIL: ExecStart is not '$want...'"; grep ExecStart "$root$unit"; exit 1; }
config=$(sed -n 's/^ExecStart=.* --config //p' "$root$unit")
test -f "$root$config" || { echo "FAIL: the unit's configuration $config is not installed"; exit 1; }
# The default dependencies (sysinit.target, ...) must resolve inside the root too.
mkdir -p "$root/usr/lib/systemd/system"
for t in /usr/lib/systemd/system/*.target /lib/systemd/system/*.target; do
  [ -e "$t" ] && cp -n "$t" "$root/usr/lib/systemd/system/" 2>/dev/null || true
done
out=$(systemd-analyze verify --root="$root" "$unit" 2>&1) || { echo "FAIL: systemd-analyze verify:"; echo "$out"; exit 1; }
if printf '%s\n' "$out" | grep -q 'terraind'; then
  echo "FAIL: systemd-analyze verify warns about the unit:"; echo "$out"; exit 1
fi
# The installed configuration must be one the daemon accepts.
"$root$prefix/bin/terraind" run --config "$root$config" --check-config || {
  echo "FAIL: the installed configuration does not validate"; exit 1; }
# ... and the model it names must be installed beside it (the relative path resolves there).
model=$(awk '/^model:/{m=1; next} m && /^[^ #]/{m=0} m && $1=="path:"{print $2; exit}' "$root$config")
case $model in /*) ;; *) model=$(dirname "$config")/$model ;; esac
test -f "$root$model" || { echo "FAIL: the configuration's model $model is not installed"; exit 1; }
echo "OK: $unit verified in $root"
