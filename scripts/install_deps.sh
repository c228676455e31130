#!/usr/bin/env bash
# Installs the Debian 12 packages Helica needs to build, test and plot. Idempotent: packages
# already present are skipped by apt-get; safe to run any number of times.
set -euo pipefail
PKGS=(
  build-essential cmake pkg-config git
  libeigen3-dev          # small dense linear algebra (inertia tensors, rotations)
  libtomlplusplus-dev    # TOML config parser with source positions for error messages
  libcli11-dev           # command-line parsing with subcommands
  nlohmann-json3-dev     # summary.json writing/reading
  libfmt-dev             # formatting of messages and tables
  libgtest-dev libgmock-dev  # unit tests
  libbenchmark-dev       # micro-benchmarks
  libomp-dev             # OpenMP runtime headers (GCC's libgomp comes with g++)
  libmujoco-dev          # multibody dynamics for MBD-DEM co-simulation
  libopenmpi-dev openmpi-bin  # MPI: studies and sweeps over many processes and machines (docs/cluster.md)
  python3 python3-matplotlib python3-numpy  # plots (PNG/SVG)
)
# --deep: also what scripts/check_deep.sh needs (clang's libFuzzer and sanitizer runtimes).
if [ "${1:-}" = "--deep" ]; then
  PKGS+=(clang libclang-rt-dev)
fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PKGS[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install_deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
