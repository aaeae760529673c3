"""Stage-2 training speed (SyncNet on a frozen DiscoNet): steady-state seconds per step.

    python benchmarks/stage2_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt
    python benchmarks/stage2_speed.py --init ... model.feature_cache_gib=0     # without the feature cache

Three training batches of the default world under the exponential channel are each stepped twice;
the second pass is timed (so the feature cache is warm, as it is after the first epochs of a long
run). To compare with an earlier commit, check it out (``git worktree add /tmp/old <commit>``) and
run this script with ``PYTHONPATH=/tmp/old/src`` and ``--conf /tmp/old/conf``.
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
    parser.add_argument("--conf", default=str(Path(__file__).resolve().parents[1] / "conf"))
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("overrides", nargs="*", help="extra config overrides")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    overrides = [
        "method=disconet_syncnet", "model=two_stage", f"model.init_from={args.init}", "channel=exponential",
        "data=default", "data.batch_size=8", *args.overrides,
    ]
    with initialize_config_dir(config_dir=str(Path(args.conf).resolve()), version_base=None):
        cfg = compose("config", overrides=overrides)
    torch.manual_seed(0)
    model, datamodule = build_model(cfg).train(), build_datamodule(cfg)
    datamodule.setup("fit")
    optimiser = torch.optim.Adam([p for p in model.parameters() if p.requires_grad], 1e-3)
    loader = iter(datamodule.train_dataloader())
    batches = [next(loader) for _ in range(3)]

    def step(batch) -> None:
        losses = model._losses(batch, model(batch))
        optimiser.zero_grad()
        losses["loss"].backward()
        optimiser.step()

    for batch in batches:
        step(batch)
    start = time.perf_counter()
    for batch in batches:
        step(batch)
    seconds = (time.perf_counter() - start) / len(batches)
    link_steps = 0  # as latcoop.callbacks.throughput.link_steps, inline: older checkouts lack it
    for batch in batches:
        tau = batch.tau[batch.neighbour_mask]
        link_steps += int((tau[tau > 0] + batch.history - 1).sum())
    print(
        f"{seconds:.2f} s/step, {batches[0].batch_size / seconds:.2f} samples/s, "
        f"{link_steps / len(batches) / seconds:.1f} link-steps/s ({args.threads} thread(s); largest tau per batch "
        f"{[int(b.tau.max()) for b in batches]})"
    )


if __name__ == "__main__":
    main()
