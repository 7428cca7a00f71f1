#!/usr/bin/env bash
# Installs, from Debian 12's own archive, whatever grainlab needs that is missing. Idempotent: does
# nothing (and needs no network) when everything is already there. Run as root (or with sudo).
set -euo pipefail
packages=(g++ make cmake libtbb-dev libeigen3-dev libcgal-dev libhdf5-dev libbenchmark-dev catch2
          libtomlplusplus-dev nlohmann-json3-dev zlib1g-dev parallel lammps liggghts libcli11-dev libcairo2-dev fonts-dejavu-core
          pkg-config python3-matplotlib python3-h5py python3-numpy python3-pandas slurmctld slurmd slurm-client)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all build dependencies present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
