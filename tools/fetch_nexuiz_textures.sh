#!/usr/bin/env bash
# Fetches the Nexuiz textures (Debian package nexuiz-textures) and
# unpacks them into DIR (default .cache/nexuiz): DIR/textures.pk3 (a zip of
# the game's map textures, read as is by tools/build_textures.py),
# DIR/copyright (the package's licence, free-form GPL-2+), DIR/VERSION (its Debian version).
# Idempotent: does nothing when DIR is already complete.
set -euo pipefail
dir=${1:-.cache/nexuiz}
if [ -f "$dir/.complete" ]; then exit 0; fi
mkdir -p "$dir/debs"
cd "$dir/debs"
if ! ls nexuiz-textures_*.deb >/dev/null 2>&1; then
  apt-get download nexuiz-textures 2>/dev/null || {
    apt-get update -qq && apt-get download nexuiz-textures; }
fi
cd ..
rm -rf pkg
dpkg -x debs/nexuiz-textures_*.deb pkg
cp pkg/usr/share/games/nexuiz/data/textures.pk3 textures.pk3
cp pkg/usr/share/doc/nexuiz-textures/copyright copyright
dpkg-deb -f debs/nexuiz-textures_*.deb Version > VERSION
rm -rf pkg
touch .complete
