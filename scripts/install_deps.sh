#!/usr/bin/env bash
# Installs every Debian package vikd needs (build, tests, benchmarks, training, plots).
# Idempotent: installs only what is missing, and says nothing when everything is present.
# Uses sudo only when not already root.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libceres-dev libsuitesparse-dev libeigen3-dev
  liburdfdom-dev liburdfdom-headers-dev
  libopencv-dev
  libgflags-dev libgoogle-glog-dev libgtest-dev libgmock-dev libbenchmark-dev libyaml-cpp-dev
  nlohmann-json3-dev
  librosbag-dev librosbag-storage-dev libsensor-msgs-dev libgeometry-msgs-dev libnav-msgs-dev
  libtf2-msgs-dev libstd-msgs-dev
  python3-torch python3-numpy python3-matplotlib python3-yaml
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "install_deps: installing ${#missing[@]} package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install_deps: done"
