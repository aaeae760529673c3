"""Stage-2 speed of one exact speed-up against the code it replaced, as a ratio within one run.

    python research/probes/ab_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt resample
    python research/probes/ab_speed.py --init ... gather
    python research/probes/ab_speed.py --stage1 resample    # DiscoNet's own training step (the head upsamples) instead

Two copies of SyncNet's stage 2 on the same frozen DiscoNet (stage2_speed.stage2_config), stepped
alternately on the same batches (stage2_speed.alternating_seconds): the first with the replaced
code put back for its forward pass, the second as the package is.

- ``resample``: torch's ``F.interpolate`` (bilinear) and ``F.avg_pool2d`` instead of
  ``latcoop.core.resample``'s matrix products, wherever the compensators and the head call them;
- ``gather``: the feature cache handed every received and current grid of the batch, gathered up
  front, instead of a function that gathers only the rows it must encode.

Both replaced forms compute the same function (the tests compare them), so the ratio is speed alone.
``--stage1`` steps DiscoNet's own training (method=disconet, the default world, batches of 8) instead.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

import torch
import torch.nn.functional as F
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig
from stage2_speed import (  # the script's own folder
    CONF,
    adam,
    alternating_seconds,
    stage2_config,
    training_batches,
)

import latcoop.components.compensators.direct as direct
import latcoop.components.compensators.pyramid_lstm as pyramid_lstm
import latcoop.components.compensators.recurrent as recurrent
import latcoop.components.heads.anchor as anchor
import latcoop.model.pipelines.intermediate as intermediate
from latcoop.core import resample
from latcoop.run.build import build_model

REPLACED = {"old": False}  # whether the model stepping now runs the replaced code


def put_back_torch_resampling() -> None:
    """Route every caller of latcoop.core.resample to torch's operators while REPLACED["old"]."""

    def upsample(x, size):
        if REPLACED["old"]:
            return F.interpolate(x, size=tuple(size), mode="bilinear", align_corners=False)
        return resample.upsample_bilinear(x, size)

    def pool(x, kernel):
        return F.avg_pool2d(x, kernel, ceil_mode=True) if REPLACED["old"] else resample.avg_pool(x, kernel)

    for module in (pyramid_lstm, recurrent, direct, anchor):
        if hasattr(module, "upsample_bilinear"):
            module.upsample_bilinear = upsample
        if hasattr(module, "avg_pool"):
            module.avg_pool = pool


def put_back_eager_gathering() -> None:
    """While REPLACED["old"], the feature cache gets all of a batch's grids, gathered up front."""
    lazy = intermediate._grids_of_rows

    def grids_of_rows(grids, links, k=None):
        rows_of = lazy(grids, links, k)
        if not REPLACED["old"]:
            return rows_of
        return rows_of(torch.arange(links.shape[0] * (k or 1), device=links.device))

    intermediate._grids_of_rows = grids_of_rows


CHANGES: dict[str, Callable[[], None]] = {"resample": put_back_torch_resampling, "gather": put_back_eager_gathering}


def detector_config(overrides: list[str]) -> DictConfig:
    """DiscoNet's own training on the default world, batches of 8."""
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose("config", overrides=["method=disconet", "data=default", "data.batch_size=8", *overrides])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", help="the trained DiscoNet checkpoint (stage 1; not with --stage1)")
    parser.add_argument("--stage1", action="store_true", help="time DiscoNet's own training step instead of stage 2")
    parser.add_argument("--precision", choices=("32-true", "bf16-mixed"), default="bf16-mixed")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("change", choices=sorted(CHANGES))
    parser.add_argument("overrides", nargs="*", help="extra config overrides (both copies)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    if args.stage1 == bool(args.init):
        parser.error("give --init (stage 2 on that DiscoNet) or --stage1, not both")
    cfg = detector_config(args.overrides) if args.stage1 else stage2_config(args.init, overrides=args.overrides)
    CHANGES[args.change]()
    models = []
    for old in (True, False):
        torch.manual_seed(0)
        model = build_model(cfg).train()
        forward = model.forward

        def flagged(batch, forward=forward, old=old):
            REPLACED["old"] = old
            return forward(batch)

        model.forward = flagged  # the backward replays what this forward recorded
        models.append(model)
    batches = training_batches(cfg, 3)
    before, after = alternating_seconds(models, [adam(m) for m in models], batches, args.precision, args.rounds)
    print(f"{args.change} ({args.precision}, {args.threads} thread(s)): the replaced code {before:.3f} s/step, "
          f"the package's {after:.3f} s/step: {before / after:.2f}x")


if __name__ == "__main__":
    main()
