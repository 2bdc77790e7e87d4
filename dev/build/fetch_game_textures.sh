#!/usr/bin/env bash
# Fetches a game's textures from its Debian package and unpacks them into DIR:
# DIR/<pk3 file> (a zip of the game's textures, read as is by
# dev/build/textures.py), DIR/copyright (the package's licences) and
# DIR/VERSION (its Debian version). Idempotent: does nothing when DIR is complete.
#   dev/build/fetch_game_textures.sh PACKAGE PATH/IN/PACKAGE/TEXTURES.pk3 DIR
set -euo pipefail
package=$1
pk3=$2
dir=$3
if [ -f "$dir/.complete" ]; then exit 0; fi
for tool in apt-get dpkg dpkg-deb; do
  command -v "$tool" >/dev/null 2>&1 || { echo "error: $0 needs '$tool', which is not on PATH (Debian: apt-get install ${tool%%-*})" >&2; exit 127; }
done
mkdir -p "$dir/debs"
cd "$dir/debs"
if ! ls "${package}"_*.deb >/dev/null 2>&1; then
  apt-get download "$package" 2>/dev/null || {
    apt-get update -qq && apt-get download "$package"; }
fi
cd ..
rm -rf pkg
dpkg -x debs/"${package}"_*.deb pkg
cp "pkg/$pk3" "$(basename "$pk3")"
cp "pkg/usr/share/doc/$package/copyright" copyright
dpkg-deb -f debs/"${package}"_*.deb Version > VERSION
rm -rf pkg
touch .complete
