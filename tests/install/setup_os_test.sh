#!/usr/bin/env bash
# scripts/setup on a system it does not know: /etc/os-release replaced (a bind mount in a mount namespace of its
# own) by another system's; it must refuse before installing anything and list the packages to install.
# Usage: setup_os_test.sh SOURCE_DIR WORK_DIR
set -euo pipefail
source="$(realpath "${1:?source dir}")"
work="${2:?work dir}"
rm -rf "$work" && mkdir -p "$work"
printf 'ID=plan9\nVERSION_ID="4"\n' >"$work/os-release"
status=0
unshare -m bash -c "mount --bind '$work/os-release' /etc/os-release && '$source/scripts/setup' release" \
  >"$work/out" 2>"$work/err" || status=$?
[[ $status -eq 1 ]] || { echo "FAIL: scripts/setup exited $status on an unknown system" >&2; cat "$work/err" >&2; exit 1; }
for want in "plan9 4" "Debian 12 or 13, Ubuntu" "libhiredis-dev" "libtorch-dev" "cmake --preset release"; do
  grep -q "$want" "$work/err" || { echo "FAIL: its message does not say \"$want\":" >&2; cat "$work/err" >&2; exit 1; }
done
grep -q "installing" "$work/err" && { echo "FAIL: it installed packages first" >&2; exit 1; }
echo "scripts/setup refuses an unknown system and lists the packages"
