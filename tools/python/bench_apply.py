#!/usr/bin/env python3
"""bvhfit.apply throughput from Python against the C++ apply (bvhfit-bench apply).

usage: bench_apply.py SOURCE TARGET [REPEATS]
Prints frames/s of bvhfit.apply (whole clip into numpy arrays), best of REPEATS runs.
The C++ side is `bvhfit-bench apply`, which runs this script and prints the ratio.
"""
import sys
import time

import bvhfit


def main():
    if len(sys.argv) not in (3, 4):
        print(__doc__, file=sys.stderr)
        return 2
    repeats = int(sys.argv[3]) if len(sys.argv) == 4 else 7
    try:
        src = bvhfit.load_bvh(sys.argv[1])
        rig = bvhfit.load_rig(sys.argv[2])
        cfg = bvhfit.solve(src, rig, bvhfit.map(src, rig))
    except bvhfit.Error as e:
        print(f"bench_apply: {e}", file=sys.stderr)
        return 2
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        frames = bvhfit.apply(src, rig, cfg)
        best = min(best, time.perf_counter() - start)
    n = frames["rotations"].shape[0]
    print(f"python apply: {n} frames x {frames['rotations'].shape[1]} nodes, best {best * 1e3:.3f} ms, "
          f"frames_per_s {n / best:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
