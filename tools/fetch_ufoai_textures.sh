#!/usr/bin/env bash
# Fetches the UFO: Alien Invasion textures (Debian package ufoai-textures) and
# unpacks them into DIR (default .cache/ufoai): DIR/0textures.pk3 (a zip of
# the game's textures, read as is by tools/build_textures.py) and
# DIR/copyright (the package's per-file licences), DIR/VERSION (its Debian version).
# Idempotent: does nothing when DIR is already complete.
set -euo pipefail
dir=${1:-.cache/ufoai}
if [ -f "$dir/.complete" ]; then exit 0; fi
mkdir -p "$dir/debs"
cd "$dir/debs"
if ! ls ufoai-textures_*.deb >/dev/null 2>&1; then
  apt-get download ufoai-textures 2>/dev/null || {
    apt-get update -qq && apt-get download ufoai-textures; }
fi
cd ..
rm -rf pkg
dpkg -x debs/ufoai-textures_*.deb pkg
cp pkg/usr/share/games/ufoai/base/0textures.pk3 0textures.pk3
cp pkg/usr/share/doc/ufoai-textures/copyright copyright
dpkg-deb -f debs/ufoai-textures_*.deb Version > VERSION
rm -rf pkg
touch .complete
