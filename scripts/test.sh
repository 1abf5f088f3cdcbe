#!/usr/bin/env bash
# Installs what is needed, builds, checks the layering and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
python3 scripts/check-layers.py
scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 600
