#!/usr/bin/env bash
# Set-up (packages + build), then every test through ctest, with output on failure.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
BUILD_DIR=${BVHFIT_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${BVHFIT_JOBS:-$(nproc)}"
