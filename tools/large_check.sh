#!/usr/bin/env bash
# The large-input check (issue 8): generates a ~1 GB BVH by repeating the frames of
# ../shared/datasets/bvh/assimp_cmu/01_03.bvh, then runs `info`, `clean`, `retarget` to
# .bvh (onto a BVH rig) and `retarget` to .glb (onto RobotExpressive) on it under
# /usr/bin/time -v and prints wall time and peak RSS of each next to the file size
# (goals: about twice the file for info, clean and .bvh output; at most 3x for .glb,
# issue 15). Everything runs under `nice -n 19`; the generated files are deleted at the
# end (never commit them).
#   tools/large_check.sh [MB]        (default 1024; BVHFIT_BIN=build/bin/bvhfit,
#                                     BVHFIT_LARGE_DIR=build-large, BVHFIT_LARGE_TARGET=rig,
#                                     BVHFIT_LARGE_GLB_TARGET=glTF rig,
#                                     BVHFIT_LARGE_RUNS="info clean retarget retarget_glb")
set -euo pipefail
cd "$(dirname "$0")/.."
MB=${1:-1024}
BIN=${BVHFIT_BIN:-build/bin/bvhfit}
DIR=${BVHFIT_LARGE_DIR:-build-large}
TARGET=${BVHFIT_LARGE_TARGET:-../shared/datasets/bvh/makehuman_cmu/10_01_cmu_biovision_style.bvh}
GLB_TARGET=${BVHFIT_LARGE_GLB_TARGET:-../shared/datasets/gltf/quaternius_cc0/RobotExpressive_robot.glb}
RUNS=${BVHFIT_LARGE_RUNS:-info clean retarget retarget_glb}
SRC=../shared/datasets/bvh/assimp_cmu/01_03.bvh
[ -x "$BIN" ] || { echo "large_check: $BIN is missing (build it first)" >&2; exit 1; }
mkdir -p "$DIR"
BIG=$DIR/large.bvh
trap 'rm -f "$BIG" "$DIR"/large_* "$DIR"/frames.txt' EXIT

header_lines=$(grep -n -m1 '^Frame Time' "$SRC" | cut -d: -f1)
tail -n +"$((header_lines + 1))" "$SRC" >"$DIR/frames.txt"
frames_per_copy=$(wc -l <"$DIR/frames.txt")
copy_bytes=$(stat -c %s "$DIR/frames.txt")
copies=$(( (MB * 1024 * 1024 + copy_bytes - 1) / copy_bytes ))
head -n "$header_lines" "$SRC" | sed "s/^Frames:.*/Frames: $((copies * frames_per_copy))/" >"$BIG"
for _ in $(seq "$copies"); do cat "$DIR/frames.txt"; done >>"$BIG"
size=$(stat -c %s "$BIG")
printf 'large_check: %s: %d bytes (%.0f MiB), %d frames (%d copies of 01_03)\n' "$BIG" "$size" \
  "$(echo "$size / 1048576" | bc -l)" "$((copies * frames_per_copy))" "$copies"

run() {  # NAME ARGS...
  local name=$1; shift
  case " $RUNS " in *" $name "*) ;; *) return 0 ;; esac
  local log=$DIR/large_time_$name.txt
  local rc=0
  nice -n 19 /usr/bin/time -v "$BIN" "$@" >"$DIR/large_out_$name.txt" 2>"$log" || rc=$?
  local kb wall cpu
  kb=$(awk -F': ' '/Maximum resident set size/ { print $2 }' "$log")
  wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { print $2 }' "$log")
  cpu=$(awk -F': ' '/User time|System time/ { s += $2 } END { print s }' "$log")
  printf 'large_check: %-12s exit %d  wall %s  cpu %.1f s  peak RSS %.0f MiB = %.2f x file\n' "$name" "$rc" "$wall" \
    "$cpu" "$(echo "$kb / 1024" | bc -l)" "$(echo "$kb * 1024 / $size" | bc -l)"
  if [ "$rc" != 0 ]; then grep -v '^\s' "$log" | head -5 | sed 's/^/large_check:   /'; fi
  rm -f "$DIR"/large_out_*.bvh "$DIR"/large_out_*.glb "$DIR"/large_out_*.cfg
}
run info info "$BIG"
run clean clean "$BIG" -o "$DIR/large_out_clean.bvh"
run retarget retarget "$BIG" "$TARGET" -o "$DIR/large_out_retarget.bvh"
run retarget_glb retarget "$BIG" "$GLB_TARGET" -o "$DIR/large_out_retarget.glb"
