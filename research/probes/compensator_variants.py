"""Relative cost of SyncNet variants: one forward and backward pass over a batch of links.

    python research/probes/compensator_variants.py > research/snapshots/compensator_variants.txt

A stage-2 batch of the default world (8 ego frames x 4 links, C = 64 on 32 x 32 cells, k = 3,
exponential latency with mean 5) through the compensator alone, 1 thread, the best of three
repeats per variant, interleaved so that machine load hits every variant alike: the ratios to the
default (``base``) are what this measures, not absolute speed.
"""

from __future__ import annotations

import platform
import time

import torch

from latcoop.components.compensators.syncnet import SyncNet
from latcoop.core.presets import preset

VARIANTS = {
    "base": {},
    "correlation=2": {"correlation": 2},
    "hidden=16": {"hidden": 16},
    "hidden=16 correlation=2": {"hidden": 16, "correlation": 2},
    "hidden=32": {"hidden": 32},
}


def main(links: int = 32, repeats: int = 3) -> None:
    torch.set_num_threads(1)
    torch.manual_seed(0)
    args = {k: v for k, v in preset("compensator", "syncnet", encoder={"channels": 64}, data={"history": 3}).items() if k != "name"}
    history, ego = torch.randn(links, 3, 64, 32, 32), torch.randn(links, 64, 32, 32)
    tau = torch.distributions.Exponential(1 / 5.0).sample((links,)).round().clamp(0, 10).long()

    def attention(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid((a * b).mean(1, keepdim=True))

    models = {name: SyncNet(**{**args, **extra}) for name, extra in VARIANTS.items()}
    seconds: dict[str, list[float]] = {name: [] for name in VARIANTS}
    for _ in range(repeats):
        for name, model in models.items():
            start = time.perf_counter()
            out = model(history, tau, ego, attention)
            (out.feature.square().mean() + out.attention.mean()).backward()
            seconds[name].append(time.perf_counter() - start)
    print(f"links={links} k=3 C=64@32x32 threads=1 | {time.strftime('%Y-%m-%d %H:%M')} {platform.node()} "
          f"{platform.machine()} torch {torch.__version__}")
    print(f"{'variant':<26}{'parameters':>11}{'s/batch':>9}{'x base':>8}")
    base = min(seconds["base"])
    for name, model in models.items():
        best = min(seconds[name])
        print(f"{name:<26}{sum(p.numel() for p in model.parameters()):>11,}{best:>9.2f}{best / base:>8.2f}")


if __name__ == "__main__":
    main()
