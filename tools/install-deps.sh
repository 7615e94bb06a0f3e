#!/usr/bin/env bash
# Installs the Debian 12 packages sinter needs (idempotent; skips apt when all are present).
set -euo pipefail
pkgs=(build-essential cmake git pkg-config libeigen3-dev nlohmann-json3-dev libsqlite3-dev sqlite3
      libcli11-dev libfmt-dev libspdlog-dev libvalijson-dev libssl-dev googletest libgtest-dev
      libbenchmark-dev gnuplot-nox valgrind
      libsuitesparse-dev libopenblas-dev  # CHOLMOD (the Cholesky preconditioner) and its BLAS
      evolver-nox python3  # evolver-nox, python3: tools/surfaces/ and its test
      slurm-wlm munge  # tests/slurm/one-node-cluster.sh: a real one-node SLURM cluster
      clang libclang-rt-14-dev libomp-14-dev)  # tools/tsan.sh: TSan runtime, LLVM's libomp, Archer
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if ((${#missing[@]})); then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
