"""Which estimator can learn the moved traffic: feature-space skill of compensators trained on dumped links.

The cheap diagnostic before any stage-2 run: the links of a frozen detector (each link's k received
maps warped to the ego's now, its tau, the ego's map, the true current map and the moving cells)
are dumped once; candidate compensators are then trained on them alone, with the stage-2 feature
loss (``model.feature_loss=motion``: squared error, moving cells weight 1 and the rest
``static_weight``, divided by the stale message's), and validated on dumped validation links every
``--every`` steps: skill = 1 - SSE(estimate) / SSE(stale), on all, moving and static cells.

    python research/probes/estimator_probe.py dump --init runs/benchmark/train/disconet/checkpoints/last.ckpt --out runs/probe
    python research/probes/estimator_probe.py train --links runs/probe syncnet 'direct ego=false' ...
    python research/probes/estimator_probe.py dump ... --out runs/probe-motion data.supervision=motion
    python research/probes/estimator_probe.py ceiling --links runs/probe --other runs/probe-motion

A candidate is a registered compensator name followed by ``key=value`` constructor overrides of its
preset (``conf/compensator/<name>.yaml``). No detection loss and no head: this says how well each
design estimates features, not what AP that buys (the stage-2 benchmark says that).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
import yaml
from hydra import compose, initialize_config_dir

from latcoop.core.presets import preset
from latcoop.core.records import Compensated
from latcoop.core.registry import get
from latcoop.evaluation.skill import REGIONS, squared_errors
from latcoop.model.losses import motion_feature_loss
from latcoop.run.build import build_datamodule, build_model

CONF = Path(__file__).resolve().parents[1] / "conf"
STATIC_WEIGHT = float(preset("model", "default")["static_weight"])  # the stage-2 loss of conf/model/default.yaml


def dump(init: str, out: Path, batches: dict[str, int], overrides: list[str]) -> None:
    """Write ``<split>.pt`` with the links of ``batches[split]`` batches of 8 (float16 maps)."""
    overrides = [
        "method=disconet_syncnet", "model=two_stage", f"model.init_from={init}", "channel=exponential",
        "data=default", "data.batch_size=8", "model.feature_cache_gib=1", *overrides,
    ]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    model, datamodule = build_model(cfg).eval(), build_datamodule(cfg)
    datamodule.setup("fit")
    captured: dict[str, torch.Tensor] = {}

    def record(history, tau, ego, attention_fn=None):  # the compensator's inputs, passed on unchanged
        captured.update(history=history, tau=tau, ego=ego)
        return Compensated(feature=history[:, -1])

    model.compensator.forward = record
    out.mkdir(parents=True, exist_ok=True)
    for split, count in batches.items():
        loader = datamodule.train_dataloader() if split == "train" else datamodule.val_dataloader()
        parts: dict[str, list[torch.Tensor]] = {k: [] for k in ("history", "tau", "ego", "target", "moving")}
        start = time.perf_counter()
        with torch.no_grad():
            for index, batch in enumerate(loader):
                if index == count:
                    break
                result = model(batch)
                targets = model._targets(batch, result)
                for key in ("history", "tau", "ego"):  # float16 halves the memory; tau stays integer
                    parts[key].append(captured[key] if key == "tau" else captured[key].half())
                parts["target"].append(targets["feature"].half())
                parts["moving"].append(targets["moving"].half())
        data = {k: torch.cat(v) for k, v in parts.items()}
        torch.save(data, out / f"{split}.pt")
        print(f"{split}: {data['tau'].numel()} links from {count} batches in {time.perf_counter() - start:.0f} s")


def candidate(spec: str, channels: int, history: int) -> torch.nn.Module:
    """``name key=value ...`` -> the compensator built from its preset with those overrides."""
    name, *pairs = spec.split()
    args = {k: v for k, v in preset("compensator", name, encoder={"channels": channels}, data={"history": history}).items() if k != "name"}
    for pair in pairs:
        key, value = pair.split("=", 1)
        args[key] = yaml.safe_load(value)
    return get("compensator", name)(**args)


def attention_fn(ego, other):  # FASE's branch needs some attention; a fixed similarity suffices here
    return torch.sigmoid((ego * other).mean(1, keepdim=True))


TAU_BINS = ((1, 3), (4, 6), (7, 10))


def validate(model, val: dict[str, torch.Tensor], chunk: int = 64) -> tuple[list[float], list[float]]:
    """Skill on all / moving / static cells over every link with tau > 0, and on moving cells per tau bin."""
    sums = torch.zeros(len(TAU_BINS), 2, 3, dtype=torch.float64)
    model.eval()
    with torch.no_grad():
        for s in range(0, val["tau"].numel(), chunk):
            part = {k: v[s : s + chunk].float() if k != "tau" else v[s : s + chunk] for k, v in val.items()}
            late = part["tau"] > 0
            tau = part["tau"][late]
            out = model(part["history"][late], tau, part["ego"][late], attention_fn).feature
            stale = part["history"][late][:, -1]
            target, moving = part["target"][late], part["moving"][late]
            errors = torch.stack([squared_errors(out, target, moving), squared_errors(stale, target, moving)], 1).double()
            for b, (low, high) in enumerate(TAU_BINS):
                sums[b] += errors[(tau >= low) & (tau <= high)].sum(0)
    model.train()
    total = sums.sum(0)
    return (1 - total[0] / total[1]).tolist(), (1 - sums[:, 0, 1] / sums[:, 1, 1]).tolist()


def load_links(links: Path, split: str) -> dict[str, torch.Tensor]:
    """``<links>/<split>.pt`` as written by ``dump``; a missing file is one line naming the fix."""
    path = links / f"{split}.pt"
    if not path.is_file():
        raise SystemExit(f"{path} does not exist: write it first with `python research/probes/estimator_probe.py dump --out {links} ...`.")
    return torch.load(path)


def train(links: Path, specs: list[str], steps: int, every: int, batch: int, lr: float, seed: int) -> None:
    data = {split: load_links(links, split) for split in ("train", "val")}
    n, k, c = data["train"]["history"].shape[:3]
    for spec in specs:
        torch.manual_seed(seed)
        model = candidate(spec, c, k)
        optimiser = torch.optim.Adam(model.parameters(), lr)
        late = torch.nonzero(data["train"]["tau"] > 0).squeeze(1)
        seen = {key: v[: len(data["val"]["tau"])] for key, v in data["train"].items()}
        params = sum(p.numel() for p in model.parameters())
        print(f"== {spec} ({params:,} parameters)", flush=True)
        start, generator = time.perf_counter(), torch.Generator().manual_seed(seed)
        for step in range(1, steps + 1):
            pick = late[torch.randint(len(late), (batch,), generator=generator)]
            part = {key: v[pick].float() if key != "tau" else v[pick] for key, v in data["train"].items()}
            out = model(part["history"], part["tau"], part["ego"], attention_fn)
            stale = part["history"][:, -1]
            loss = motion_feature_loss(out.feature, stale, part["target"], part["moving"], STATIC_WEIGHT)
            if out.estimate is not None:
                loss = loss + motion_feature_loss(out.estimate, stale, part["target"], part["moving"], STATIC_WEIGHT)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            if step % every == 0 or step == steps:
                skill, by_tau = validate(model, data["val"])
                shown = "  ".join(f"{r} {v:.3f}" for r, v in zip(REGIONS, skill, strict=True))
                shown += "  | moving at tau " + " ".join(f"{lo}-{hi}: {v:.3f}" for (lo, hi), v in zip(TAU_BINS, by_tau, strict=True))
                fitted = validate(model, seen)[0][1]  # the same on training links: is the plateau a fit or a generalisation limit?
                shown += f"  | train moving {fitted:.3f}"
                print(f"step {step:5d}  loss {loss.item():.3f}  val skill: {shown}  ({time.perf_counter() - start:.0f} s)", flush=True)


def ceiling(links: Path, other: Path) -> None:
    """The skill, against ``links``' target, of ``other``'s target as the estimate (the same links
    dumped with another ``data.supervision``): e.g. how much of the current target the motion
    target (all that a compensator can know) explains. Dumps of different lengths are compared on
    the links both hold (the same loader order, so the shorter one's are the longer one's first)."""
    for split in ("val", "train"):
        data, alternative = load_links(links, split), load_links(other, split)
        n = min(len(data["tau"]), len(alternative["tau"]))  # a shorter dump compares on the links it holds
        data, alternative = ({k: v[:n] for k, v in d.items()} for d in (data, alternative))
        if not torch.equal(data["tau"], alternative["tau"]) or not torch.equal(data["history"], alternative["history"]):
            raise SystemExit(f"{links} and {other} hold different links ({split}); dump both with the same checkpoint and seeds.")
        late = torch.nonzero(data["tau"] > 0).squeeze(1)
        sums = torch.zeros(2, 3, dtype=torch.float64)
        for s in range(0, len(late), 256):
            pick = late[s : s + 256]
            target, moving = data["target"][pick].float(), data["moving"][pick].float()
            sums[0] += squared_errors(alternative["target"][pick].float(), target, moving).double().sum(0)
            sums[1] += squared_errors(data["history"][pick, -1].float(), target, moving).double().sum(0)
        skill = (1 - sums[0] / sums[1]).tolist()
        print(f"{split}: {len(late)} links; skill of {other}'s target: " + "  ".join(f"{r} {v:.3f}" for r, v in zip(REGIONS, skill, strict=True)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("dump", help="dump the links of a frozen detector")
    d.add_argument("--init", required=True, help="the trained DiscoNet checkpoint")
    d.add_argument("--out", type=Path, required=True)
    d.add_argument("--train-batches", type=int, default=150)
    d.add_argument("--val-batches", type=int, default=12)
    d.add_argument("overrides", nargs="*", help="extra config overrides (e.g. data.supervision=motion)")
    t = sub.add_parser("train", help="train candidates on dumped links")
    t.add_argument("--links", type=Path, required=True)
    t.add_argument("--steps", type=int, default=600)
    t.add_argument("--every", type=int, default=100)
    t.add_argument("--batch", type=int, default=32, help="links per step (a stage-2 batch of 8 holds about 32)")
    t.add_argument("--lr", type=float, default=1e-3)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    t.add_argument("specs", nargs="+", help="'name key=value ...' per candidate")
    c = sub.add_parser("ceiling", help="the skill of another dump's target (another supervision) as the estimate")
    c.add_argument("--links", type=Path, required=True)
    c.add_argument("--other", type=Path, required=True)
    args = parser.parse_args()
    if args.command == "dump":
        dump(args.init, args.out, {"train": args.train_batches, "val": args.val_batches}, args.overrides)
    elif args.command == "ceiling":
        ceiling(args.links, args.other)
    else:
        if args.threads:
            torch.set_num_threads(args.threads)
        train(args.links, args.specs, args.steps, args.every, args.batch, args.lr, args.seed)


if __name__ == "__main__":
    main()
