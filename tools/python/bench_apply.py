#!/usr/bin/env python3
"""bvhfit.apply throughput from Python against the C++ apply (bvhfit-bench api).

usage: bench_apply.py SOURCE TARGET [REPEATS]
Prints frames/s of plan.apply (frames only) and of bvhfit.apply (prepare_apply + frames),
whole clip into numpy arrays, best of REPEATS runs.
The C++ side is `bvhfit-bench api`, which runs this script and prints the ratio.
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
    def best_of(run):
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            result = run()
            best = min(best, time.perf_counter() - start)
        return best, result

    whole_s, frames = best_of(lambda: bvhfit.apply(src, rig, cfg))
    plan = bvhfit.prepare_apply(src, rig, cfg)
    plan_s, _ = best_of(lambda: plan.apply())
    n, nodes = frames["rotations"].shape[:2]
    # Two lines the C++ bench reads: the frames alone, and prepare + frames.
    print(f"python plan.apply: {n} frames x {nodes} nodes, best {plan_s * 1e3:.3f} ms, frames_per_s {n / plan_s:.1f}")
    print(f"python bvhfit.apply (prepare + frames): best {whole_s * 1e3:.3f} ms, whole_frames_per_s {n / whole_s:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
