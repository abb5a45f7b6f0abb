#!/usr/bin/env bash
# Installs the Debian packages almmpc needs, only those missing (idempotent). Run as root.
set -euo pipefail
packages=(
  g++ cmake make pkg-config
  libeigen3-dev coinor-libipopt-dev libsuitesparse-dev nlohmann-json3-dev
  catch2 libcli11-dev libbenchmark-dev libsdp-dev
  gnuplot-nox gcc-arm-none-eabi libnewlib-arm-none-eabi
  clang libclang-rt-14-dev clang-format
  parallel time procps qemu-system-arm
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "almmpc: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi
