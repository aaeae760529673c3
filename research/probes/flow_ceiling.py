"""How far moving features can go: the skill of the stale map moved by the world's true motion.

For a trained warping compensator's checkpoint, on validation batches at the training latency
model (exponential, mean 5, clipped to 10): the feature-space skill (``latcoop.evaluation.skill``) of

- the compensator's estimate, and
- the stale map moved along the world's own backward motion (``latcoop.data.motion.motion_flow``
  at the feature map's resolution, ``latcoop.model.flow_loss.target_flow``): a perfect flow with
  nothing else (where a moved car left, the flow is 0, so its old feature stays);

and how far the compensator's own flow follows that motion (``latcoop.model.flow_loss.flow_agreement``):
its error and size on moving and static cells, and the share of the motion it follows.

    python research/probes/flow_ceiling.py runs/r3/syncnet_corr2/checkpoints/last.ckpt --batches 6
"""

from __future__ import annotations

import argparse

import torch

from latcoop.evaluation.skill import REGIONS, squared_errors
from latcoop.geometry.warp import sample_flow, target_flow
from latcoop.model.flow_loss import flow_agreement
from latcoop.run.build import checkpoint_validation


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", help="a stage-2 checkpoint of a warping compensator on the synthetic world")
    parser.add_argument("--batches", type=int, default=6, help="validation batches of 8 (the benchmark validates on 6)")
    args = parser.parse_args(argv)
    # flow_weight only so that the batches carry the world's motion (the model is built already)
    model, loader = checkpoint_validation(
        args.checkpoint, {"name": "exponential", "mean": 5.0, "max_tau": 10, "drop": 0.0, "seed": 0}, {"flow_weight": 1.0})
    sums = {name: torch.zeros(3, dtype=torch.float64) for name in ("stale", "estimate", "true motion")}
    agreement: dict[str, float] = {}
    with torch.no_grad():
        for index, batch in enumerate(loader):
            if index == args.batches:
                break
            out = model(batch)
            targets = model._targets(batch, out)
            stale = out["stale"]
            flow, _ = target_flow(batch.motion_flow[batch.neighbour_mask], tuple(stale.shape[-2:]), model.range_m)
            for name, value in (("stale", stale), ("estimate", out["estimate"].feature), ("true motion", sample_flow(stale, flow))):
                sums[name] += squared_errors(value, targets["feature"], targets["moving"]).double().sum(0)
            if out["estimate"].flow is not None:
                for key, value in flow_agreement(out["estimate"].flow, batch.motion_flow[batch.neighbour_mask], model.range_m).items():
                    agreement[key] = agreement.get(key, 0.0) + float(value)
    for name in ("estimate", "true motion"):
        skill = 1 - sums[name] / sums["stale"]
        print(f"{name:12s} " + "  ".join(f"skill ({region}) {value:.3f}" for region, value in zip(REGIONS, skill.tolist(), strict=True)))
    if agreement:
        a = agreement
        print(f"learnt flow  error (moving) {a['error_moving_sum'] / a['moving_cells']:.3f} cells, (static) "
              f"{a['error_static_sum'] / a['static_cells']:.3f}; size (moving) {a['flow_moving_sum'] / a['moving_cells']:.3f}, "
              f"(static) {a['flow_static_sum'] / a['static_cells']:.3f}; the motion's size (moving) "
              f"{a['motion_moving_sum'] / a['moving_cells']:.3f}; share of the motion followed {a['along'] / a['motion_sq']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
