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
# The main job: map + solve + apply the walk onto the shipped demo rig (A-pose, non-aligned
# local axes; `build/bin/bvhfit-gen rig -o datasets/demo_rig.gltf` regenerates it).
"$BIN" retarget datasets/walk_cmu31.bvh datasets/demo_rig.gltf -o "$OUT/walk_on_demo_rig.glb"
# The picture in the README (docs/demo.png is a copy of it): the walk above, the rig's skinned
# mesh below (render --mesh).
"$BIN" render datasets/walk_cmu31.bvh datasets/demo_rig.gltf --cfg "$OUT/walk_on_demo_rig.cfg" \
  -o "$OUT/demo.png" --size 1200x440 --view three-quarter --mesh
