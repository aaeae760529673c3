"""Stage-2 step time with oneDNN's kernel cache at its default size (1024) and at latcoop's (8192).

    python research/probes/kernel_cache.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt [--pairs 4] [overrides]
    python research/probes/kernel_cache.py --init ... --misses     # also: how many kernels each setting compiles, and in how long

The cache size is read once per process, so the two settings cannot share one: each measurement is
a run of ``stage2_speed.py`` (bf16-mixed, one thread) in its own process, the two settings
alternating and their order swapped every pair, so a machine whose speed changes weighs on both
alike. Prints each pair's seconds per step and the ratio of the means.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent / "stage2_speed.py"
SIZES = ("1024", "8192")  # oneDNN's default; latcoop's (latcoop/__init__.py)


def run(size: str, init: str, overrides: list[str], verbose: bool = False) -> str:
    env = {**os.environ, "ONEDNN_PRIMITIVE_CACHE_CAPACITY": size}
    if verbose:
        env["ONEDNN_VERBOSE"] = "profile_create"
    command = [sys.executable, str(SCRIPT), "--init", init, "--precision", "bf16-mixed", *overrides]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    return done.stdout


def seconds_per_step(output: str) -> float:
    return float(re.search(r"([0-9.]+) s/step", output).group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", required=True, help="the trained DiscoNet checkpoint (stage 1)")
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--misses", action="store_true", help="also count the kernels each setting compiles (one run each)")
    parser.add_argument("overrides", nargs="*", help="config overrides passed to stage2_speed.py")
    args = parser.parse_args()
    if args.misses:
        for size in SIZES:
            output = run(size, args.init, args.overrides, verbose=True)
            # oneDNN's verbose line of a made kernel ends with the milliseconds it took
            compiled = [float(line.rsplit(",", 1)[1]) for line in output.splitlines() if ",create:cache_miss," in line]
            print(f"cache {size}: {len(compiled)} kernels compiled in {sum(compiled):.0f} ms, "
                  f"{output.count('create:cache_hit')} found in the cache (6 steps: 3 batches, twice)")
    totals = {size: 0.0 for size in SIZES}
    for pair in range(args.pairs):
        order = SIZES if pair % 2 == 0 else SIZES[::-1]
        times = {size: seconds_per_step(run(size, args.init, args.overrides)) for size in order}
        for size in SIZES:
            totals[size] += times[size]
        print(f"pair {pair + 1}: cache 1024 {times['1024']:.3f} s/step, cache 8192 {times['8192']:.3f} s/step, "
              f"{times['1024'] / times['8192']:.2f}x", flush=True)
    if args.pairs:
        print(f"mean: {totals['1024'] / args.pairs:.3f} against {totals['8192'] / args.pairs:.3f} s/step, "
              f"{totals['1024'] / totals['8192']:.2f}x")


if __name__ == "__main__":
    main()
