#!/usr/bin/env bash
# Set-up, then the main job on the data bvhfit ships in datasets/.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
BIN=build/bin/bvhfit
OUT=${BVHFIT_DEMO_OUT:-build/demo}
mkdir -p "$OUT"
"$BIN" info datasets/walk_cmu31.bvh
"$BIN" clean datasets/walk_cmu31.bvh -o "$OUT/walk_cmu31.clean.bvh"
