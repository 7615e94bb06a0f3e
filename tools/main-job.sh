#!/usr/bin/env bash
# The main job: a small real campaign (studies/ci-mini.json) into results/ci-mini.db, then figures.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/build.sh
mkdir -p results
sinter=build/release/app/sinter
$sinter campaign run studies/ci-mini.json --db results/ci-mini.db
$sinter plot results/ci-mini.db --out results/ci-mini
echo "database: results/ci-mini.db   figures: results/ci-mini/"
