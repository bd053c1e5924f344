#!/usr/bin/env bash
# Installs every Debian package the project needs to build, test and run.
# Idempotent and non-interactive; Debian packages only, nothing downloaded from elsewhere.
# Usage: deploy/install-deps.sh            (uses sudo when not root)
set -euo pipefail

packages=(
  # build tools
  build-essential cmake ninja-build pkg-config git
  # the compiler cache: a rebuild, or another clone on the same machine, recompiles only what changed
  ccache
  # DDS: Fast DDS 2.9, Fast CDR, the IDL code generator and the fastdds CLI
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools libtinyxml2-dev libasio-dev libssl-dev
  # another vendor's DDS (Cyclone DDS: C library and idlc), for the interoperability test
  cyclonedds-dev cyclonedds-tools
  # recordings (airhockey record / replay)
  libsqlite3-dev
  # the health monitor's Prometheus endpoint
  prometheus-cpp-dev
  # maths, configuration, logging, command lines
  libeigen3-dev libyaml-cpp-dev libspdlog-dev libfmt-dev libcli11-dev
  # tests and benchmarks
  libgtest-dev libgmock-dev googletest libbenchmark-dev
  # physics, vision, learning (used by the simulator, vision and learner components)
  libmujoco-dev libopencv-dev libopencv-contrib-dev libtorch-dev libopenblas0-pthread
  # the PyTorch peer of the SAC benchmark (bench/sac/peer_pytorch.py, run with /usr/bin/python3)
  python3-torch
  # pictures of results
  gnuplot-nox
  # process tools used by the launcher tests
  procps psmisc
  # network namespaces, veth pairs and bridges of the multi-host test (ip, ss; unshare is in util-linux)
  iproute2 util-linux
  # systemd-analyze, for the service units' test (deploy/systemd)
  systemd
  # DDS Security: the lab's PKI (deploy/security/make-pki.sh)
  openssl
  # the Debian package (cpack -G DEB: dpkg-shlibdeps, dpkg-deb)
  dpkg-dev
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

# Socket buffer limits for DDS (deploy/sysctl/60-airhockey-dds.conf): raised, never lowered; kept
# across reboots in /etc/sysctl.d. Where /proc/sys cannot be written (a container), a warning.
raise_socket_limits() {
  local conf key want have
  conf="$(dirname "$0")/sysctl/60-airhockey-dds.conf"
  # Through /proc/sys directly: procps (sysctl) may not be installed yet.
  for key in net.core.rmem_max net.core.wmem_max; do
    want="$(sed -n "s/^${key} *= *//p" "$conf")"
    have="$(cat "/proc/sys/${key//.//}" 2>/dev/null || echo 0)"
    if [ "$have" -lt "$want" ]; then
      if echo "$want" | $SUDO tee "/proc/sys/${key//.//}" >/dev/null 2>&1; then
        echo "install-deps: $key raised from $have to $want"
      else
        echo "install-deps: WARNING: cannot raise $key from $have to $want (UDP socket buffers stay capped)" >&2
      fi
    fi
  done
  $SUDO install -D -m 644 "$conf" /etc/sysctl.d/60-airhockey-dds.conf 2>/dev/null ||
    echo "install-deps: WARNING: cannot install /etc/sysctl.d/60-airhockey-dds.conf" >&2
}
raise_socket_limits

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done"
