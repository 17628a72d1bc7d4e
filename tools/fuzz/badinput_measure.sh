#!/usr/bin/env bash
# Wall time and peak RSS of `bvhfit` on every generated bad input (the corpus of
# tests/badinput_*_test.cpp). The tests write their corpus and a manifest of the exact
# CLI arguments when BVHFIT_BADINPUT_KEEP is set; each line is then rerun here under
# /usr/bin/time. Timing lives here, not in the tests (STYLE: no timed unit tests).
#   tools/fuzz/badinput_measure.sh [BUILD_DIR]     (default: build)
# Prints one line per case (seconds, peak RSS MiB, exit code, arguments) and a summary.
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD=${1:-build}
KEEP=$(mktemp -d /tmp/bvhfit_badinput_XXXXXX)
trap 'rm -rf "$KEEP"' EXIT
for t in badinput_bvh_test badinput_files_test; do
  # The tests' own pass/fail does not matter here; only the corpus they write.
  BVHFIT_BADINPUT_KEEP=$KEEP "$BUILD/bin/$t" --gtest_filter='*Corpus*' >/dev/null 2>&1 || true
done
[ -s "$KEEP/manifest.tsv" ] || { echo "badinput_measure: no corpus written (are the tests built in $BUILD?)" >&2; exit 1; }
max_s=0; max_kb=0; n=0; bad=0
while IFS=$'\t' read -r -a args; do
  n=$((n + 1))
  /usr/bin/time -f '%e %M' -o "$KEEP/time.txt" "$BUILD/bin/bvhfit" "${args[@]}" >/dev/null 2>&1 && rc=0 || rc=$?
  read -r s kb <"$KEEP/time.txt" || { s=0; kb=0; }
  # /usr/bin/time writes "Command exited with non-zero status N" first on failure.
  if ! [[ $s =~ ^[0-9.]+$ ]]; then read -r s kb < <(tail -1 "$KEEP/time.txt"); fi
  [ "$rc" = 2 ] || bad=$((bad + 1))
  printf '%6.2fs %7.1fMiB exit %d  %s\n' "$s" "$(echo "$kb / 1024" | bc -l)" "$rc" "${args[*]//$KEEP\//}"
  if (( $(echo "$s > $max_s" | bc -l) )); then max_s=$s; fi
  if (( kb > max_kb )); then max_kb=$kb; fi
done <"$KEEP/manifest.tsv"
printf 'badinput_measure: %d cases, max %.2fs, max peak RSS %.1f MiB, %d not exit 2\n' \
  "$n" "$max_s" "$(echo "$max_kb / 1024" | bc -l)" "$bad"
