#!/usr/bin/env bash
# Fetches the OpenArena 0.8.1 textures (Debian package openarena-081-textures) and
# unpacks them into DIR (default .cache/openarena): DIR/pak4-textures.pk3 (a zip of
# the game's map textures, read as is by tools/build_textures.py),
# DIR/copyright (the package's licences, machine-readable), DIR/VERSION (its Debian version).
# Idempotent: does nothing when DIR is already complete.
set -euo pipefail
dir=${1:-.cache/openarena}
if [ -f "$dir/.complete" ]; then exit 0; fi
mkdir -p "$dir/debs"
cd "$dir/debs"
if ! ls openarena-081-textures_*.deb >/dev/null 2>&1; then
  apt-get download openarena-081-textures 2>/dev/null || {
    apt-get update -qq && apt-get download openarena-081-textures; }
fi
cd ..
rm -rf pkg
dpkg -x debs/openarena-081-textures_*.deb pkg
cp pkg/usr/share/games/openarena/baseoa/pak4-textures.pk3 pak4-textures.pk3
cp pkg/usr/share/doc/openarena-081-textures/copyright copyright
dpkg-deb -f debs/openarena-081-textures_*.deb Version > VERSION
rm -rf pkg
touch .complete
