#!/usr/bin/env bash
# Installs the MuJoCo 3.17.0 C library and headers from the PyPI wheel `mujoco==3.17.0`
# into `<checkout>/.mujoco` (git-ignored). Idempotent: does nothing when already installed.
#
#   deploy/install-mujoco.sh            # install into ./.mujoco
#   MUJOCO_WHEEL=/path/to.whl deploy/install-mujoco.sh   # use a wheel already downloaded
#
# Layout afterwards:
#   .mujoco/lib/libmujoco.so.3.17.0   (and libmujoco.so -> libmujoco.so.3.17.0)
#   .mujoco/include/mujoco/*.h
set -euo pipefail

VERSION=3.17.0
root=$(cd "$(dirname "$0")/.." && pwd)
dest="$root/.mujoco"

if [ -f "$dest/lib/libmujoco.so.$VERSION" ] && [ -f "$dest/include/mujoco/mujoco.h" ]; then
  echo "MuJoCo $VERSION already installed in $dest"
  exit 0
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

wheel=${MUJOCO_WHEEL:-}
if [ -z "$wheel" ]; then
  echo "downloading the mujoco==$VERSION wheel from PyPI ..."
  python3 -m pip download --quiet --no-deps --only-binary=:all: \
    --dest "$tmp" "mujoco==$VERSION"
  wheel=$(ls "$tmp"/mujoco-"$VERSION"-*.whl | head -n 1)
fi

echo "unpacking $wheel"
python3 - "$wheel" "$tmp/unpacked" <<'PY'
import sys, zipfile
zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])
PY

so=$(find "$tmp/unpacked/mujoco" -maxdepth 1 -name "libmujoco.so.$VERSION" | head -n 1)
if [ -z "$so" ]; then
  echo "error: libmujoco.so.$VERSION not found in the wheel" >&2
  exit 1
fi
mkdir -p "$dest/lib" "$dest/include"
cp "$so" "$dest/lib/"
ln -sf "libmujoco.so.$VERSION" "$dest/lib/libmujoco.so"
rm -rf "$dest/include/mujoco"
cp -r "$tmp/unpacked/mujoco/include/mujoco" "$dest/include/"
echo "MuJoCo $VERSION installed in $dest"
