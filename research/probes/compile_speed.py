"""Would ``torch.compile`` speed up SyncNet's stage 2? Eager against compiled, as a ratio within one run.

    python research/probes/compile_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt --what cells
    python research/probes/compile_speed.py --init ... --what step      # the LSTM step and the flow read-out

Two copies of the same SyncNet on the same frozen DiscoNet; in one, ``--what`` is compiled
(``cells``: both pyramid conv-LSTM cells; ``step``: the compensator's whole ``_step`` and ``_flow``,
with dynamic shapes, as the rolled links shrink). Four training batches are stepped once by each to
warm the feature caches and compile, then three times more, the two copies alternating (their order
swapped every round), so a load that changes during the run weighs on both alike. A step's time
is its forward, losses and backward (stage2_speed.train_step), not the optimiser's update.
"""

from __future__ import annotations

import argparse
import time

import torch
from stage2_speed import adam, alternating_seconds, stage2_config, training_batches  # the script's own folder

from latcoop.run.build import build_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", required=True, help="the trained DiscoNet checkpoint (stage 1)")
    parser.add_argument("--what", choices=("cells", "step"), default="cells")
    parser.add_argument("--precision", choices=("32-true", "bf16-mixed"), default="bf16-mixed")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cfg = stage2_config(args.init)
    models = []
    for _ in range(2):
        torch.manual_seed(0)
        models.append(build_model(cfg).train())
    compensator = models[1].compensator
    if args.what == "cells":
        compensator.cell_feature.compile(dynamic=True)
        compensator.cell_attention.compile(dynamic=True)
    else:
        compensator._step = torch.compile(compensator._step, dynamic=True)
        compensator._flow = torch.compile(compensator._flow, dynamic=True)
    batches = training_batches(cfg, 4)
    begin = time.perf_counter()
    eager, compiled = alternating_seconds(models, [adam(m) for m in models], batches, args.precision)
    print(f"warm-up (compilation included) and timed rounds: {time.perf_counter() - begin:.0f} s")
    print(
        f"--what {args.what}, {args.precision}, {args.threads} thread(s): eager {eager:.3f} s/step, "
        f"compiled {compiled:.3f} s/step; compiled is {eager / compiled:.2f}x eager's speed"
    )


if __name__ == "__main__":
    main()
