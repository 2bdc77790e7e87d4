#!/usr/bin/env bash
# A Debian 13 root with Python 3.13 for the Blender versions that need it (bpy 5.1 and newer),
# built from Debian's packages and PyPI only, then a command run inside it.
#
#   dev/debian13.sh ROOT VENV BPY NUMPY -- COMMAND...
#
# ROOT (e.g. .cache/debian13) is made once with debootstrap; VENV (a path inside the root, e.g.
# /opt/bpy52) gets bpy==BPY, numpy==NUMPY and requirements.txt's other pins once. The repository's
# parent folder is bound at /src, so ../shared resolves as it does outside, and COMMAND runs as
# root in /src/<repository> with VENV's bin first on PATH. Idempotent: a rerun only runs COMMAND.
set -euo pipefail
root=$1 venv=$2 bpy=$3 numpy=$4
shift 4
[ "${1:-}" = "--" ] && shift
repo=$(pwd)
parent=$(dirname "$repo")
name=$(basename "$repo")

need() {
  for tool in "$@"; do
    command -v "$tool" >/dev/null 2>&1 || { echo "error: $0 needs '$tool' (Debian package: $tool), and it is not on PATH" >&2; exit 127; }
  done
}
need mount umount chroot
[ "$(id -u)" = 0 ] || { echo "error: $0 makes a chroot and binds folders into it, so it runs as root" >&2; exit 2; }

# Only Debian's own packages: the Python Blender's wheel is built for, and the libraries bpy loads.
PACKAGES=python3.13,python3.13-venv,libpython3.13,ca-certificates,libgomp1,libx11-6,libxrender1,libxxf86vm1,\
libxfixes3,libxi6,libxkbcommon0,libsm6,libice6,libgl1,libegl1,libglx0,libwayland-client0,libxext6,libdbus-1-3
if [ ! -f "$root/.complete" ]; then
  if ! command -v debootstrap >/dev/null 2>&1; then
    command -v apt-get >/dev/null 2>&1 || need debootstrap
    apt-get install -y -qq debootstrap >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq debootstrap; }
  fi
  # A root left with folders bound into it (a run killed hard) must not be deleted through them.
  if grep -q " $(realpath -m "$root")/" /proc/mounts; then
    echo "error: $root still has folders mounted in it; unmount them (grep $root /proc/mounts) and rerun" >&2; exit 2
  fi
  rm -rf "$root" "$root.partial"
  debootstrap --variant=minbase --include="$PACKAGES" trixie "$root.partial" http://deb.debian.org/debian >&2
  mv "$root.partial" "$root"
  touch "$root/.complete"
fi
cp /etc/ssl/certs/ca-certificates.crt "$root/etc/ssl/certs/ca-certificates.crt"
[ -f /etc/resolv.conf ] && cp /etc/resolv.conf "$root/etc/resolv.conf"
ln -sf /proc/self/mounts "$root/etc/mtab"

mounted=()
cleanup() {
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do umount "${mounted[i]}" 2>/dev/null || umount -l "${mounted[i]}"; done
}
trap cleanup EXIT
bind() {  # bind SOURCE TARGET-in-root
  mkdir -p "$root$2"
  mount --bind "$1" "$root$2"
  mounted+=("$root$2")
}
bind /proc /proc
bind /dev /dev
bind /sys /sys
bind "$parent" /src

run() { chroot "$root" /usr/bin/env -i HOME=/root LANG=C.UTF-8 PATH="$venv/bin:/usr/bin:/bin" \
          PIP_DISABLE_PIP_VERSION_CHECK=1 /bin/bash -c "cd /src/$name && $1"; }

stamp="$venv/.installed-$bpy-$numpy-$(sha256sum requirements.txt | cut -c1-16)"
if [ ! -f "$root$stamp" ]; then
  run "test -x $venv/bin/python || python3.13 -m venv $venv"
  grep -v -E '^(bpy|numpy)==' requirements.txt > "$root/tmp/requirements.txt"
  run "python -m pip install --quiet bpy==$bpy numpy==$numpy -r /tmp/requirements.txt" >&2
  touch "$root$stamp"
fi
run "$(printf '%q ' "$@")"
