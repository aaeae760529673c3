"""Cost of each compensator: parameters and forward time per ego frame.

    python -m latcoop.bench.compensator_cost                 # every preset, on CPU
    python -m latcoop.bench.compensator_cost --preset paper --device cuda

One ego frame = ``links`` neighbour links compensated together (E = links), k received frames,
every link at latency ``tau``. Feature-level compensators get a stand-in for DiscoNet's attention
network (1x1 convs 2C -> 128 -> 32 -> 8 -> 1), whose own cost is included in the FASE/SyncNet
timings (FASE calls it on every received frame). ``kalman`` gets ``boxes`` detections per frame.
"""

from __future__ import annotations

import argparse
import platform
import time

import torch
from torch import nn

from latcoop.components.compensators.bev_flow import BEVFlow
from latcoop.components.compensators.direct import DirectEstimation
from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.kalman import KalmanCompensator
from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.recurrent import RecurrentCompensator
from latcoop.components.compensators.syncnet import SyncNet
from latcoop.components.compensators.syncnet_direct import SyncNetDirect
from latcoop.components.compensators.ve import VanillaEstimation
from latcoop.latency.frames import FRAME_S

_CPU = {"hidden": 16, "scales": 2, "modulation_hidden": 16}  # conf/compensator/*.yaml
_PAPER = {"hidden": 64, "scales": 3, "modulation_hidden": 32}  # conf/experiment/paper_v2xsim.yaml
PRESETS = {  # name: (channels C, feature map size h = w, conv-LSTM sizes)
    "default": (64, 32, _CPU),  # today's encoder=bev_unet on the default world: 64 @ 32 x 32
    "cpu": (64, 16, _CPU),  # the earlier coarse encoder (stride 8): 64 @ 16 x 16
    "paper": (64, 32, _PAPER),  # the release's compressed messages: 64 @ 32 x 32
    "paper256": (256, 32, _PAPER),  # uncompressed collaboration layer: 256 @ 32 x 32
}
FEATURE = {
    "none": NoCompensation,
    "ve": VanillaEstimation,
    "fase": FeatureAttentionSymbioticEstimation,
    "syncnet": SyncNet,
    "direct": DirectEstimation,
    "syncnet_direct": SyncNetDirect,
    "bev_flow": BEVFlow,
}


def stand_in_attention(channels: int) -> nn.Module:
    """DiscoNet-sized per-cell attention MLP on concat(ego, candidate)."""
    widths = [2 * channels, 128, 32, 8]
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:], strict=True):
        layers += [nn.Conv2d(a, b, 1), nn.ReLU(inplace=True)]
    net = nn.Sequential(*layers, nn.Conv2d(widths[-1], 1, 1))
    return net


def _timed(fn, repeats: int, device: torch.device) -> float:
    """Median seconds of ``fn()`` over ``repeats`` runs after one warm-up."""
    fn()
    times = []
    for _ in range(repeats):
        if device.type == "cuda":
            torch.cuda.synchronize()
        start = time.perf_counter()
        fn()
        if device.type == "cuda":
            torch.cuda.synchronize()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def measure(
    preset: str, links: int, k: int, tau: int, boxes: int, repeats: int, device: torch.device
) -> list[tuple]:
    """Rows (preset, compensator, parameters, ms per ego frame)."""
    channels, size, sizes = PRESETS[preset]
    history = torch.randn(links, k, channels, size, size, device=device)
    ego = torch.randn(links, channels, size, size, device=device)
    latency = torch.full((links,), tau, dtype=torch.long, device=device)
    attention = stand_in_attention(channels).to(device).eval()

    def attention_fn(a, b):
        return attention(torch.cat([a, b], dim=1))

    rows = []
    with torch.no_grad():
        for name, cls in FEATURE.items():
            extra = sizes if issubclass(cls, RecurrentCompensator) else {}  # the conv-LSTM sizes; the rest keep their defaults
            module = cls(channels=channels, history=k, **extra).to(device).eval()
            params = sum(p.numel() for p in module.parameters())
            seconds = _timed(lambda m=module: m(history, latency, ego, attention_fn), repeats, device)
            rows.append((preset, name, params, seconds * 1e3))
        kalman = KalmanCompensator().to(device)
        det = torch.rand(links, k, boxes, 5, device=device) * 60 - 30
        scores = torch.rand(links, k, boxes, device=device)
        mask = torch.ones(links, k, boxes, dtype=torch.bool, device=device)
        seconds = _timed(lambda: kalman(det, scores, mask, latency, FRAME_S), repeats, device)
        rows.append((preset, "kalman", 0, seconds * 1e3))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", choices=[*PRESETS, "all"], default="all")
    parser.add_argument("--links", type=int, default=4, help="neighbour links per ego frame")
    parser.add_argument("--history", type=int, default=3, help="k received frames")
    parser.add_argument("--tau", type=int, default=5, help="latency of every link (frames)")
    parser.add_argument("--boxes", type=int, default=32, help="kalman: detections per received frame")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--threads", type=int, default=0, help="torch CPU threads (0 = torch's default)")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    presets = list(PRESETS) if args.preset == "all" else [args.preset]
    print(
        f"links={args.links} k={args.history} tau={args.tau} device={device} threads={torch.get_num_threads()} "
        f"| {time.strftime('%Y-%m-%d %H:%M')} {platform.node()} {platform.machine()} torch {torch.__version__}"
    )
    print(f"{'preset':<9} {'C@hxw':<9} {'compensator':<11} {'parameters':>11} {'ms/ego frame':>13}")
    for preset in presets:
        channels, size, _ = PRESETS[preset]
        for _, name, params, ms in measure(
            preset, args.links, args.history, args.tau, args.boxes, args.repeats, device
        ):
            print(f"{preset:<9} {f'{channels}@{size}x{size}':<9} {name:<11} {params:>11,} {ms:>13.2f}")


if __name__ == "__main__":
    main()
