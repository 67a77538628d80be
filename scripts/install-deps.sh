#!/usr/bin/env bash
# Installs FreeForm's build and test dependencies from Debian's packages (needs root or sudo).
# OpenBLAS is the BLAS behind CHOLMOD and ARPACK (the reference BLAS made the beam's factorisation 2x slower).
# Idempotent: packages already present are left alone, and apt-get runs only when one is missing.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libsuitesparse-dev libarpack2-dev libhdf5-dev libcgal-dev libassimp-dev
  libtbb-dev libspdlog-dev nlohmann-json3-dev libcli11-dev libnanoflann-dev libxxhash-dev
  libpng-dev libgtest-dev python3 python3-dev python3-venv
  libopenblas0-pthread
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
