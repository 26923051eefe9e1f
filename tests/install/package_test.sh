#!/usr/bin/env bash
# maf installed as a user installs it, and used without PYTHONPATH or a build tree:
# 1. `cpack -G DEB` builds the .deb; it is unpacked into a scratch root that is laid over /usr in a private
#    mount namespace (nothing on this machine changes), where /usr/bin/maf runs an experiment and a DQN
#    experiment, and Debian's python3 imports maf and runs one.
# 2. `cmake --install` into a scratch prefix laid over /usr/local: python3 finds the package there too.
# Usage: package_test.sh BUILD_DIR WORK_DIR
set -euo pipefail
build="$(realpath "${1:?build dir}")"
work="${2:?work dir}"
rm -rf "$work"
mkdir -p "$work"
work="$(realpath "$work")"
fail() { echo "FAIL: $*" >&2; exit 1; }

# --- the .deb --------------------------------------------------------------------------------------------
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" -B "$work/pkg" >"$work/cpack.log" 2>&1) \
  || { cat "$work/cpack.log" >&2; fail "cpack -G DEB failed"; }
deb="$(ls "$work"/pkg/maf_*.deb)"
dpkg-deb -c "$deb" >"$work/contents"
for f in ./usr/bin/maf ./usr/include/maf/plugin.hpp ./usr/lib/cmake/maf/mafConfig.cmake \
         ./usr/share/doc/maf/configuration.md \
         ./usr/share/doc/maf/README.md ./usr/share/maf/experiments/circle_around_center.json \
         ./usr/share/maf/experiments/models/circle_around_center_dqn.pt; do
  grep -q " $f\$" "$work/contents" || fail "the .deb has no $f"
done
grep -Eq ' \./usr/lib/python3[.0-9]*/dist-packages/maf/__init__\.py$' "$work/contents" || fail "the .deb has no Python package"
grep -Eq ' \./usr/lib/python3[.0-9]*/dist-packages/maf/_maf[^/]*\.so$' "$work/contents" || fail "the .deb has no extension module"
grep -Eq ' \./usr/lib/libmaf_learning\.so' "$work/contents" || fail "the .deb has no maf_learning"
depends="$(dpkg-deb -f "$deb" Depends)"
for d in python3 libhiredis libfmt; do
  [[ "$depends" == *"$d"* ]] || fail "the .deb's Depends ($depends) lack $d"
done
dpkg-deb -x "$deb" "$work/root"

# Inside a mount namespace of its own: the package's /usr over the machine's, read-only.
cat >"$work/in-root.sh" <<'SH'
set -euo pipefail
fail() { echo "FAIL: $*" >&2; exit 1; }
mount -t overlay overlay -o "lowerdir=$ROOT/usr:/usr" /usr
export PATH=/usr/bin:/bin
unset PYTHONPATH MAF_EXECUTABLE
[[ "$(command -v maf)" == /usr/bin/maf ]] || fail "maf is not the package's /usr/bin/maf"
maf --version | grep -q "maf $VERSION" || fail "maf --version does not say $VERSION"
mkdir -p "$WORK/runs" && cd "$WORK/runs"
maf run /usr/share/maf/experiments/circle_around_center.json --clock virtual --duration 2 --out sim >/dev/null 2>&1 \
  || fail "the installed maf did not run circle_around_center"
[[ -s sim/positions.csv ]] || fail "the installed run wrote no positions.csv"
# The DQN experiment names its model relative to the working directory: run from share/maf, records elsewhere.
(cd /usr/share/maf && maf run experiments/circle_around_center_dqn.json --clock virtual --duration 1 \
   --out "$WORK/runs/dqn" >/dev/null 2>"$WORK/dqn.err") || { cat "$WORK/dqn.err" >&2; fail "DQN run failed"; }
cd "$WORK"
/usr/bin/python3 - <<'PY' || fail "Debian's python3 could not import and run maf"
import maf, pathlib, sys
assert maf.__file__.startswith("/usr/lib/python3") and "/dist-packages/maf/" in maf.__file__, maf.__file__
run = maf.run("/usr/share/maf/experiments/hello_world.json", clock="virtual", duration=1, out="runs/python")
assert (pathlib.Path("runs/python") / "summary.json").exists(), run
PY
SH
ROOT="$work/root" WORK="$work" VERSION="${MAF_VERSION:?}" unshare -m bash "$work/in-root.sh" \
  || fail "the .deb's maf does not work from its own root"

# --- cmake --install into /usr/local -----------------------------------------------------------------------
cmake --install "$build" --prefix "$work/local" >/dev/null
cat >"$work/in-local.sh" <<'SH'
set -euo pipefail
fail() { echo "FAIL: $*" >&2; exit 1; }
mount -t overlay overlay -o "lowerdir=$LOCAL:/usr/local" /usr/local
unset PYTHONPATH MAF_EXECUTABLE
/usr/local/bin/maf --version >/dev/null || fail "/usr/local/bin/maf does not run"
cd "$WORK"
/usr/bin/python3 -c 'import maf; assert maf.__file__.startswith("/usr/local/lib/python3"), maf.__file__' \
  || fail "python3 does not find the package cmake --install put under /usr/local"
SH
LOCAL="$work/local" WORK="$work" unshare -m bash "$work/in-local.sh" || fail "the /usr/local install does not work"
echo "the .deb and the /usr/local install work: $(basename "$deb")"
