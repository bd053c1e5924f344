#!/bin/bash
# Installs the project's Debian package on a clean Debian 12 made with Debian's own tool
# (mmdebstrap), and runs the demo set from the installed files inside it: what `apt-get install
# ./airhockey_*.deb` gives on a fresh lab machine (docs/deployment.md, "The Debian package").
#
#   sudo deploy/package/install-in-chroot.sh build/airhockey_0.1.0_amd64.deb [CHROOT_DIR]
#
# Needs root and a Debian mirror (the host's apt sources; the host's downloaded packages in
# /var/cache/apt/archives are reused). Not part of the CTest suite: it downloads a base system and
# the package's dependencies (about 1.5 GB with LibTorch), which CI should not depend on;
# package_test checks the package itself on every run. The chroot is left in CHROOT_DIR (default
# a new folder under /tmp) for inspection; remove it with `rm -rf --one-file-system`.
set -euo pipefail
deb=$(realpath "${1:?usage: install-in-chroot.sh PACKAGE.deb [CHROOT_DIR]}")
dir=${2:-$(mktemp -d /tmp/airhockey-chroot.XXXXXX)}
[ "$(id -u)" = 0 ] || { echo "install-in-chroot.sh: needs root (chroot, mounts)" >&2; exit 2; }
command -v mmdebstrap > /dev/null || apt-get install -y --no-install-recommends mmdebstrap

step() { printf '\n== %s (%s)\n' "$1" "$(date -u +%H:%M:%S)"; }

if [ ! -x "$dir/usr/bin/apt-get" ]; then
  step "a minimal Debian 12 in $dir (mmdebstrap --variant=apt bookworm)"
  mmdebstrap --variant=apt --skip=cleanup/apt/lists bookworm "$dir"
fi

# The chroot's apt reuses the host's downloaded packages (same suite), and gets what is missing.
cleanup() {
  for m in "$dir/var/cache/apt/archives" "$dir/proc" "$dir/dev"; do
    mountpoint -q "$m" && umount -l "$m" || true
  done
}
trap cleanup EXIT
mount --bind /var/cache/apt/archives "$dir/var/cache/apt/archives"
mount --bind /dev "$dir/dev"
mount -t proc proc "$dir/proc"

step "apt-get install ./$(basename "$deb") in the chroot"
cp "$deb" "$dir/tmp/"
chroot "$dir" apt-get update -q
chroot "$dir" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "/tmp/$(basename "$deb")"
chroot "$dir" dpkg -s airhockey | sed -n '/^Version/p;/^Depends/p'

step "the installed command"
chroot "$dir" airhockey --help | head -5

# The demo set from the installed manifest, in a network namespace of its own (loopback only,
# so it cannot meet another DDS domain of the host) with a /dev/shm of its own.
step "airhockey launch /usr/share/airhockey/configs/launch/demo.yaml --duration-s 16 --status-after-s 12"
unshare --net --mount --fork /bin/sh -ec "
  ip link set lo up
  mount -t tmpfs -o size=512m tmpfs '$dir/dev/shm'
  chroot '$dir' /bin/sh -c 'cd /tmp && airhockey launch /usr/share/airhockey/configs/launch/demo.yaml --log-dir /tmp/demo-logs --duration-s 16 --status-after-s 12'
"
echo "install-in-chroot.sh: the package installed on a clean Debian 12 and its demo set ran (chroot: $dir)"
