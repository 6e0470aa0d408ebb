#!/usr/bin/env bash
# Installs everything meniscus needs to build, test and run on Debian 12 (idempotent; needs root or sudo).
# Shared by the README's two commands and by CI.
set -euo pipefail
pkgs=(build-essential cmake pkg-config git clang-format
      libhdf5-dev hdf5-tools libmicrohttpd-dev libjansson-dev libcurl4-openssl-dev curl
      libopenmpi-dev openmpi-bin
      slurmctld slurmd slurm-client
      python3 python3-h5py python3-numpy python3-matplotlib
      chromium)
# Slurm: tests/mpi/slurm_daemon.sh starts a private single-node cluster of its own (auth/none, so munge,
# pulled in as a dependency, is not used); the packaged services stay down without /etc/slurm/slurm.conf.
# Node.js and npm drive the browser tests; machines may already have them from another source (nodesource's
# nodejs bundles npm and conflicts with Debian's npm package), so only install what is absent.
command -v node >/dev/null 2>&1 || pkgs+=(nodejs)
command -v npm >/dev/null 2>&1 || pkgs+=(npm)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO=sudo
  echo "install-deps: installing ${missing[*]}" >&2
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
# playwright-core drives Debian's chromium in the browser tests (no browser download)
here=$(cd "$(dirname "$0")/.." && pwd)
if [ -f "$here/tests/browser/package.json" ] && [ ! -d "$here/tests/browser/node_modules/playwright-core" ]; then
  (cd "$here/tests/browser" && npm install --no-audit --no-fund --silent >/dev/null 2>&1) ||
    echo "install-deps: npm install for tests/browser failed; browser tests will be skipped" >&2
fi
echo "install-deps: ok" >&2
