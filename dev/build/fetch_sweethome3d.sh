#!/usr/bin/env bash
# Fetches the Sweet Home 3D furniture libraries (Debian packages) and unpacks
# them into DIR (default .cache/sh3d): DIR/catalogs/<Library>/ per .sh3f
# furniture library, DIR/jar/ for the application's default catalogs.
# Idempotent: does nothing when DIR is already complete.
set -euo pipefail
dir=${1:-.cache/sh3d}
if [ -f "$dir/.complete" ]; then exit 0; fi
for tool in apt-get dpkg unzip; do
  command -v "$tool" >/dev/null 2>&1 || { echo "error: $0 needs '$tool', which is not on PATH (Debian: apt-get install ${tool%%-*})" >&2; exit 127; }
done
mkdir -p "$dir/debs"
cd "$dir/debs"
if ! ls sweethome3d-furniture_*.deb >/dev/null 2>&1 || ! ls sweethome3d_*.deb >/dev/null 2>&1; then
  apt-get download sweethome3d-furniture sweethome3d 2>/dev/null || {
    apt-get update -qq && apt-get download sweethome3d-furniture sweethome3d; }
fi
cd ..
rm -rf pkg catalogs jar
dpkg -x debs/sweethome3d-furniture_*.deb pkg
dpkg -x debs/sweethome3d_*.deb pkg
mkdir -p catalogs jar
for f in pkg/usr/share/sweethome3d/furniture/*.sh3f; do
  name=$(basename "$f" .sh3f)
  mkdir -p "catalogs/$name"
  unzip -q -o "$f" -d "catalogs/$name"
done
unzip -q -o pkg/usr/share/sweethome3d/sweethome3d.jar 'com/eteks/sweethome3d/io/*' -d jar
cp pkg/usr/share/doc/sweethome3d-furniture/copyright catalogs/COPYRIGHT-furniture
cp pkg/usr/share/doc/sweethome3d/copyright jar/COPYRIGHT-app
touch .complete
