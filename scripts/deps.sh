#!/usr/bin/env bash
# Installs the Debian packages twomr needs, only those that are missing.
set -euo pipefail
# libomp-14-dev: SUNDIALS' CMake config asks for OpenMP, and clang (scripts/fuzz.sh) has its own.
# python3-dev, pybind11-dev: the Python module (python/); pytest, pandas and matplotlib: its tests
# and the worked example of docs/python.md; distributed (Dask): twomr.sweep; setuptools, pip and
# venv: `pip install ./python`.
# libhdf5-dev: twomr-sim's --out RESULT.h5 (the serial build); python3-h5py reads it back in its test.
packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libsundials-dev libboost-dev nlohmann-json3-dev
  libosmesa6-dev libpng-dev libfreetype-dev fonts-dejavu-core
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-scipy
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-pandas python3-matplotlib
  python3-distributed python3-setuptools python3-pip python3-venv
  libhdf5-dev python3-h5py
  clang libclang-rt-14-dev libomp-14-dev redis-server netcat-openbsd
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "twomr: installing ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  export DEBIAN_FRONTEND=noninteractive
  "${sudo_cmd[@]}" apt-get update -qq
  "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}"
fi
