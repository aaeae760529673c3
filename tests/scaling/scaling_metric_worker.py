"""One rank of the DDP metric test: ``python scaling_metric_worker.py RANK WORLD INIT_FILE OUT_JSON SHARDING``.

Every rank builds the same synthetic detections (``frames()``), updates a BEVAveragePrecision with
its shard only (``interleaved``: samples rank::world, as Lightning's DistributedSampler; ``blocks``:
one contiguous block per rank; ``interleaved-ids``: interleaved, each frame keyed by its index in
the whole split, as the detector does), and computes it; torchmetrics gathers the "cat" states over gloo.
Rank 0 writes the computed values as JSON.
"""

from __future__ import annotations

import json
import sys

import torch
import torch.distributed as dist

from latcoop.core.records import Detections
from latcoop.evaluation.metrics import BEVAveragePrecision

FRAMES, BATCH, SORTS = 14, 3, ("global", "frame")


def frames(seed: int = 7) -> list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Per frame: (detection boxes [D, 5], scores [D], gt boxes [M, 5]); detections are jittered
    ground truth (some good, some poor), false positives, and some frames without any detection."""
    g = torch.Generator().manual_seed(seed)
    out = []
    for f in range(FRAMES):
        m = int(torch.randint(0, 5, (1,), generator=g))
        xy = torch.rand(m, 2, generator=g) * 50 - 25
        size = torch.tensor([4.5, 2.0]) + torch.rand(m, 2, generator=g) * 0.5
        gt = torch.cat([xy, size, torch.rand(m, 1, generator=g) * 3.0], 1)
        jitter = torch.randn(m, 5, generator=g) * torch.tensor([0.6, 0.6, 0.2, 0.1, 0.15])
        false = torch.cat([torch.rand(2, 2, generator=g) * 50 - 25, torch.tensor([[4.5, 2.0]] * 2), torch.zeros(2, 1)], 1)
        boxes = torch.cat([gt + jitter, false]) if f % 5 != 3 else torch.zeros(0, 5)
        scores = torch.rand(boxes.shape[0], generator=g, dtype=torch.float64).float()
        out.append((boxes, scores, gt))
    return out


def batches(items: list) -> list[tuple[Detections, torch.Tensor, torch.Tensor, torch.Tensor]]:
    """Padded batches of BATCH frames, in order, with the frames' indices in the whole split."""
    result = []
    for start in range(0, len(items), BATCH):
        chunk = [frame for _, frame in items[start : start + BATCH]]
        ids = torch.tensor([index for index, _ in items[start : start + BATCH]])
        d = max(1, max(b.shape[0] for b, _, _ in chunk))
        m = max(1, max(g.shape[0] for _, _, g in chunk))
        boxes, scores, mask = torch.zeros(len(chunk), d, 5), torch.zeros(len(chunk), d), torch.zeros(len(chunk), d, dtype=torch.bool)
        gt, gt_mask = torch.zeros(len(chunk), m, 5), torch.zeros(len(chunk), m, dtype=torch.bool)
        for i, (b, s, g) in enumerate(chunk):
            boxes[i, : len(b)], scores[i, : len(s)], mask[i, : len(s)] = b, s, True
            gt[i, : len(g)], gt_mask[i, : len(g)] = g, True
        result.append((Detections(boxes, scores, mask), gt, gt_mask, ids))
    return result


def shard(items: list, rank: int, world: int, sharding: str) -> list:
    """This rank's (index, frame) pairs."""
    items = list(enumerate(items))
    if sharding.startswith("interleaved"):
        return items[rank::world]
    size = -(-len(items) // world)
    return items[rank * size : (rank + 1) * size]


def compute(sort: str, items: list, with_ids: bool = False) -> dict[str, float]:
    """AP of (index, frame) pairs; ``with_ids`` passes the indices as frame keys."""
    metric = BEVAveragePrecision(sort=sort)
    for det, gt, gt_mask, ids in batches(items):
        metric.update(det, gt, gt_mask, ids if with_ids else None)
    return {k: float(v) for k, v in metric.compute().items()}


def main(rank: int, world: int, init_file: str, out: str, sharding: str) -> None:
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world)
    try:
        mine = shard(frames(), rank, world, sharding)
        values = {sort: compute(sort, mine, with_ids=sharding.endswith("-ids")) for sort in SORTS}
        if rank == 0:
            with open(out, "w") as file:
                json.dump(values, file)
    finally:
        dist.destroy_process_group()


if __name__ == "__main__":
    torch.set_num_threads(1)
    main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5])
