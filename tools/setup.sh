#!/usr/bin/env bash
# Idempotent set-up: installs the Debian packages bvhfit needs (only the missing ones),
# then configures and builds into build/ (Release, ccache when present).
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config ccache
  libeigen3-dev libceres-dev libglm-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libfmt-dev nlohmann-json3-dev libtinygltf-dev libfast-float-dev libxxhash-dev
  libassimp-dev assimp-utils libcairo2-dev libgif-dev
  python3-dev python3-pybind11 pybind11-dev python3-numpy python3-pytest
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

BUILD_DIR=${BVHFIT_BUILD_DIR:-build}
JOBS=${BVHFIT_JOBS:-$(nproc)}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release ${BVHFIT_CMAKE_ARGS:-} >/dev/null
cmake --build "$BUILD_DIR" -j "$JOBS"
# Khronos glTF-Validator (npm) for the glTF output tests; skipped when already present.
if [ ! -d "$BUILD_DIR/node_modules-gltf/node_modules/gltf-validator" ] && command -v npm >/dev/null; then
  npm install --prefix "$BUILD_DIR/node_modules-gltf" gltf-validator >/dev/null || echo "setup: could not install gltf-validator"
fi
# three.js (npm, pinned) for the real-client check tests/js/three_check.mjs (client_three_test).
THREE_VERSION=0.187.0
if [ ! -f "$BUILD_DIR/node_modules-three/node_modules/three/package.json" ] ||
   ! grep -q "\"version\": \"$THREE_VERSION\"" "$BUILD_DIR/node_modules-three/node_modules/three/package.json"; then
  if command -v npm >/dev/null; then
    npm install --no-audit --no-fund --prefix "$BUILD_DIR/node_modules-three" "three@$THREE_VERSION" >/dev/null ||
      echo "setup: could not install three@$THREE_VERSION (client_three_test will skip)"
  fi
fi
# three-vrm and three-vrm-animation (npm, pinned, with the same three) for the VRM Animation
# client check tests/js/vrma_check.mjs (client_vrma_test).
VRM_VERSION=3.5.5
VRM_DIR="$BUILD_DIR/node_modules-vrm"
if [ ! -f "$VRM_DIR/node_modules/@pixiv/three-vrm-animation/package.json" ] ||
   ! grep -q "\"version\": \"$VRM_VERSION\"" "$VRM_DIR/node_modules/@pixiv/three-vrm-animation/package.json" ||
   ! grep -q "\"version\": \"$THREE_VERSION\"" "$VRM_DIR/node_modules/three/package.json" 2>/dev/null; then
  if command -v npm >/dev/null; then
    npm install --no-audit --no-fund --prefix "$VRM_DIR" "three@$THREE_VERSION" "@pixiv/three-vrm@$VRM_VERSION" \
      "@pixiv/three-vrm-animation@$VRM_VERSION" >/dev/null ||
      echo "setup: could not install @pixiv/three-vrm-animation@$VRM_VERSION (client_vrma_test will skip)"
  fi
fi
echo "setup: built $BUILD_DIR/bin/bvhfit"
