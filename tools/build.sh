#!/usr/bin/env bash
# Configures and builds the release preset (installs dependencies first).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release
