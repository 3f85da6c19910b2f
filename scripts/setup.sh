#!/usr/bin/env bash
# Installs what building and testing need on a fresh Debian machine (run as root):
# cmake for Bullet's build, libclang for the fmi crate's bindgen, valgrind, a C/C++ compiler,
# binutils' readelf and gcc's ASan/UBSan runtimes for the C ABI tests, DejaVu fonts for the text
# in PNG/GIF charts, Slurm and munge for the `trainer sweep --slurm` test (which starts its own
# single-node Slurm: scripts/local-slurm.sh), and the Python test tools (FMPy, pybullet,
# gymnasium, pytest).
set -euo pipefail
if command -v apt-get >/dev/null; then
    missing=""
    for pkg in cmake libclang-dev valgrind gcc g++ binutils libasan8 libubsan1 pkg-config fonts-dejavu-core slurm-wlm munge; do
        dpkg -s "$pkg" >/dev/null 2>&1 || missing="$missing $pkg"
    done
    if [ -n "$missing" ]; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $missing
    fi
fi
python3 -m pip install -q --disable-pip-version-check -r "$(dirname "$0")/../tests/python/requirements.txt"
