#!/usr/bin/env bash
# Fuzz one parser: tools/fuzz.sh TARGET SECONDS   (TARGET: bvh, cfg, map, rig, rig-small, gltf_json)
# Configures build-fuzz with clang + libFuzzer + ASan/UBSan, builds fuzz_TARGET, seeds a
# corpus from ../shared/datasets (copies live under build-fuzz, never in the repo) and
# from tests/fuzz_regressions/TARGET, then fuzzes for SECONDS under `nice -n 19`.
# Env: BVHFIT_FUZZ_BUILD_DIR (default build-fuzz), BVHFIT_FUZZ_FORK=1 to keep going after
# a crash (libFuzzer fork mode), BVHFIT_FUZZ_ARGS for extra libFuzzer flags.
# Crash inputs land in BUILD/fuzz/artifacts/TARGET/; the log in BUILD/fuzz/logs/.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ne 2 ]; then
  echo "usage: tools/fuzz.sh bvh|cfg|map|rig|rig-small|gltf_json SECONDS" >&2
  exit 2
fi
TARGET=$1
SECONDS_TO_RUN=$2
case "$TARGET" in
  bvh) MAX_LEN=1048576; DICT=bvh.dict ;;
  cfg) MAX_LEN=262144; DICT=cfg.dict ;;
  map) MAX_LEN=65536; DICT=map.dict ;;
  # Real rigs are mostly mesh data and run at ~5 exec/s; rig-small fuzzes the same
  # harness from the small skins only (plus a GLB made from one), at far higher speed.
  rig) MAX_LEN=262144; DICT=gltf.dict ;;
  rig-small) MAX_LEN=16384; DICT=gltf.dict ;;
  # The pre-checks only (src/gltf_check.h: GLB container, JSON nesting, fields, uris): no
  # file access, so fast; seeded as rig-small, with .gltf files up to 64 KB.
  gltf_json) MAX_LEN=65536; DICT=gltf.dict ;;
  *) echo "fuzz.sh: unknown target '$TARGET' (bvh, cfg, map, rig, rig-small, gltf_json)" >&2; exit 2 ;;
esac
DATA=../shared/datasets
[ -d "$DATA" ] || { echo "fuzz.sh: $DATA is missing (seeds come from it)" >&2; exit 1; }

BUILD=${BVHFIT_FUZZ_BUILD_DIR:-build-fuzz}
CC=clang CXX=clang++ cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DBVHFIT_FUZZ=ON -DBVHFIT_TESTS=OFF >/dev/null
HARNESS=${TARGET%-small}
nice -n 19 cmake --build "$BUILD" -j1 --target "fuzz_$HARNESS"

WORK=$BUILD/fuzz
SEEDS=$WORK/seeds/$TARGET
CORPUS=$WORK/corpus/$TARGET
ARTIFACTS=$WORK/artifacts/$TARGET
mkdir -p "$CORPUS" "$ARTIFACTS" "$WORK/logs"
rm -rf "$SEEDS"
mkdir -p "$SEEDS"

# A BVH cut to its hierarchy plus the first K frames, with the Frames: count set to K
# (same bytes otherwise: tabs, CRLF, exponents) so seeds are small and still valid.
bvh_head() {  # FILE K
  awk -v k="$2" '
    motion && /Frame Time/ { print; data = 1; next }
    motion && /Frames/ { sub(/[0-9]+/, k); print; next }
    /^[ \t]*MOTION/ { motion = 1 }
    data { if (n++ >= k) exit }
    { print }' "$1"
}
# The ROOT/JOINT names of a BVH, one per line.
bvh_names() { awk '$1 == "ROOT" || $1 == "JOINT" { print $2 }' "$1" | tr -d '\r'; }

i=0
case "$TARGET" in
  bvh)
    while IFS= read -r f; do
      i=$((i + 1))
      bvh_head "$f" 3 >"$SEEDS/$i-$(basename "$f" .bvh)-3f.bvh"
      if [ "$(stat -c %s "$f")" -le 65536 ]; then cp "$f" "$SEEDS/$i-$(basename "$f")"; fi
    done < <(find "$DATA/bvh" -name '*.bvh' | sort)
    ;;
  cfg)
    {
      echo "# cfg seed from cfg-format.md"
      grep -E '^[0-9]+;[0-9]+;' ../shared/docs/cfg-format.md
    } >"$SEEDS/doc.cfg"
    printf '# crlf\r\n0;0;(0,0,0);(0,0,0);(0,0,0);(0,0,0);\r\n1 ; 2 ; ( 1.5 , -2e1 , 3 ) ; (0,0,0);(0,0,0);(0,0,0)\r\n' \
      >"$SEEDS/lenient.cfg"
    find . -path ./build\* -prune -o -name '*.cfg' -size -256k -print | while IFS= read -r f; do
      i=$((i + 1)); cp "$f" "$SEEDS/repo-$i.cfg"
    done
    ;;
  map)
    while IFS= read -r f; do
      i=$((i + 1))
      { echo "# identity overrides for $(basename "$f")"; bvh_names "$f" | awk '{ print $1 " = " $1 }'; } \
        >"$SEEDS/$i-$(basename "$f" .bvh).map"
    done < <(find "$DATA/bvh" -name '*.bvh' | sort)
    printf 'Hips=Root # trailing comment\r\n\t LeftArm  =  UpperArm.L\n\n# only a comment\n' >"$SEEDS/spacing.map"
    ;;
  rig-small|gltf_json)
    find "$DATA/gltf" -name '*.gltf' -size -"$((MAX_LEN / 1024))"k -exec cp {} "$SEEDS/" \;
    # The same small skin as a GLB: 12-byte header, then one JSON chunk padded to 4 bytes.
    json=$(tr -d '\n' <"$DATA/gltf/synthetic_skins/SimpleSkin_bevy.gltf")
    while [ $(( ${#json} % 4 )) -ne 0 ]; do json+=" "; done
    le32() { printf "\\x%02x\\x%02x\\x%02x\\x%02x" $(($1 & 255)) $((($1 >> 8) & 255)) $((($1 >> 16) & 255)) $((($1 >> 24) & 255)); }
    # shellcheck disable=SC2059
    { printf 'glTF'; printf "$(le32 2)$(le32 $((20 + ${#json})))$(le32 ${#json})"; printf 'JSON'; printf '%s' "$json"; } \
      >"$SEEDS/SimpleSkin.glb"
    ;;
  rig)
    while IFS= read -r f; do
      i=$((i + 1)); cp "$f" "$SEEDS/$i-$(basename "$f")"
    done < <(find "$DATA/gltf" \( -name '*.gltf' -o -name '*.glb' \) -size -"$((MAX_LEN / 1024))"k | sort)
    ;;
esac
REGRESSIONS=tests/fuzz_regressions/$HARNESS
mkdir -p "$REGRESSIONS"

LOG=$WORK/logs/$TARGET-$(date +%Y%m%d-%H%M%S).log
FLAGS=(-max_total_time="$SECONDS_TO_RUN" -rss_limit_mb=2048 -malloc_limit_mb=2048 -max_len="$MAX_LEN"
       -timeout=60 -dict="tools/fuzz/$DICT" -artifact_prefix="$ARTIFACTS/" -print_final_stats=1)
if [ "${BVHFIT_FUZZ_FORK:-0}" = 1 ]; then
  FLAGS+=(-fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1)
fi
# shellcheck disable=SC2086
echo "fuzz.sh: $BUILD/bin/fuzz_$HARNESS ${FLAGS[*]} ${BVHFIT_FUZZ_ARGS:-} $CORPUS $SEEDS $REGRESSIONS (log $LOG)"
set +e
# shellcheck disable=SC2086
nice -n 19 "$BUILD/bin/fuzz_$HARNESS" "${FLAGS[@]}" ${BVHFIT_FUZZ_ARGS:-} "$CORPUS" "$SEEDS" "$REGRESSIONS" 2>&1 | tee "$LOG"
rc=${PIPESTATUS[0]}
set -e
echo "fuzz.sh: exit $rc; final stats:"
{ grep -E '^#[0-9]+.*cov:' "$LOG" | tail -1; grep -E '^(stat::|Done [0-9]+ runs)' "$LOG"; } || true
ls "$ARTIFACTS" 2>/dev/null | sed 's/^/fuzz.sh: artifact /'
exit "$rc"
