"""Would ``torch.compile`` speed up SyncNet's stage 2? Eager against compiled, as a ratio within one run.

    python benchmarks/compile_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt --what cells
    python benchmarks/compile_speed.py --init ... --what step      # the LSTM step and the flow read-out

Two copies of the same SyncNet on the same frozen DiscoNet; in one, ``--what`` is compiled
(``cells``: both pyramid conv-LSTM cells; ``step``: the compensator's whole ``_step`` and ``_flow``,
with dynamic shapes, as the rolled links shrink). Four training batches are stepped once by each to
warm the feature caches and compile, then three times more, the two copies alternating (their order
swapped every round), so a load that changes during the run weighs on both alike.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from latcoop.build import build_datamodule, build_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", required=True, help="the trained DiscoNet checkpoint (stage 1)")
    parser.add_argument("--what", choices=("cells", "step"), default="cells")
    parser.add_argument("--precision", choices=("32-true", "bf16-mixed"), default="bf16-mixed")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    overrides = [
        "method=disconet_syncnet", "model=two_stage", f"model.init_from={args.init}", "channel=exponential",
        "data=default", "data.batch_size=8",
    ]
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base=None):
        cfg = compose("config", overrides=overrides)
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
    datamodule = build_datamodule(cfg)
    datamodule.setup("fit")
    loader = iter(datamodule.train_dataloader())
    batches = [next(loader) for _ in range(4)]
    optimisers = [torch.optim.Adam([p for p in m.parameters() if p.requires_grad], 1e-3) for m in models]

    def step(which: int, batch) -> float:
        model, optimiser = models[which], optimisers[which]
        begin = time.perf_counter()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=args.precision == "bf16-mixed"):
            losses = model._losses(batch, model(batch))
        optimiser.zero_grad()
        losses["loss"].backward()
        optimiser.step()
        return time.perf_counter() - begin

    begin = time.perf_counter()
    for batch in batches:
        step(0, batch), step(1, batch)
    print(f"warm-up, compilation included: {time.perf_counter() - begin:.0f} s")
    seconds = [0.0, 0.0]
    rounds = 3
    for round_ in range(rounds):
        for batch in batches:
            for which in (0, 1) if round_ % 2 == 0 else (1, 0):
                seconds[which] += step(which, batch)
    steps = rounds * len(batches)
    print(
        f"--what {args.what}, {args.precision}, {args.threads} thread(s): eager {seconds[0] / steps:.3f} s/step, "
        f"compiled {seconds[1] / steps:.3f} s/step; compiled is {seconds[0] / seconds[1]:.2f}x eager's speed"
    )


if __name__ == "__main__":
    main()
