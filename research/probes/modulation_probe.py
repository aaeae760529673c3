"""How much of its estimate's change does SyncNet's time modulation pass on?

Time modulation blends ``out = stale + M (estimate - stale)``. Its mean confidence M over all cells
(``val/confidence``) is dominated by the cells where the estimate does not change the stale map,
where M does nothing. This prints, for a checkpoint with time modulation, on validation batches at
a fixed tau: the mean M, and the change-weighted M = sum |out - stale| / sum |estimate - stale|, the
share of the estimate's change that reaches the fuser (1: all of it, as without time modulation).

    python research/probes/modulation_probe.py runs/bench_fresh/train/syncnet/checkpoints/last.ckpt --tau 5 --batches 6
"""

from __future__ import annotations

import argparse

import torch

from latcoop.run.build import checkpoint_validation


def change_weighted_confidence(out: torch.Tensor, estimate: torch.Tensor, stale: torch.Tensor) -> tuple[float, float]:
    """(sum |out - stale|, sum |estimate - stale|): their ratio is M weighted by the estimate's change."""
    return float((out - stale).abs().sum()), float((estimate - stale).abs().sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", help="a stage-2 checkpoint of a compensator with time modulation (syncnet)")
    parser.add_argument("--tau", type=int, default=5, help="the fixed latency of every link (frames)")
    parser.add_argument("--batches", type=int, default=6, help="validation batches of 8")
    args = parser.parse_args(argv)
    model, loader = checkpoint_validation(args.checkpoint, {"name": "fixed", "tau": args.tau, "drop": 0.0, "seed": 0})
    passed = changed = confidence = cells = 0.0
    with torch.no_grad():
        for index, batch in enumerate(loader):
            if index == args.batches:
                break
            out = model(batch)
            estimate, stale = out["estimate"], out["stale"]
            if estimate.confidence is None:
                raise SystemExit(f"{args.checkpoint}: its compensator has no time modulation (no confidence M).")
            late = batch.tau[batch.neighbour_mask] > 0  # tau = 0 links pass the stale map on, M unused
            through, change = change_weighted_confidence(estimate.feature[late], estimate.estimate[late], stale[late])
            passed, changed = passed + through, changed + change
            confidence += float(estimate.confidence[late].sum())
            cells += estimate.confidence[late].numel()
    print(f"{args.checkpoint} at tau = {args.tau}: mean M {confidence / cells:.3f}, "
          f"change-weighted M {passed / changed:.3f} (sum |out - stale| / sum |estimate - stale|)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
