"""Stage-2 training speed (SyncNet on a frozen DiscoNet): steady-state seconds per step.

    python research/probes/stage2_speed.py --init runs/benchmark/train/disconet/checkpoints/last.ckpt
    python research/probes/stage2_speed.py --init ... model.feature_cache_gib=0     # without the feature cache
    python research/probes/stage2_speed.py --init ... --split     # also: where the step's time goes
    python research/probes/stage2_speed.py --init ... --split --channels-last-attention   # the attention net on NHWC tensors
    python research/probes/stage2_speed.py --init ... --precision bf16-mixed   # as trainer.precision=bf16-mixed does
    python research/probes/stage2_speed.py --init ... --precision bf16-mixed --profile   # the timed steps' operators (torch.profiler)

Three training batches of the default world under the exponential channel are each stepped twice;
the second pass is timed (so the feature cache is warm, as it is after the first epochs of a long
run). To compare with an earlier commit, check it out (``git worktree add <tmp>/old <commit>``) and
run this script with ``PYTHONPATH=<tmp>/old/src`` and ``--conf <tmp>/old/conf``.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Sequence
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from latcoop.components.compensators import recurrent
from latcoop.run.build import build_datamodule, build_model

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--init", required=True, help="the trained DiscoNet checkpoint (stage 1)")
    parser.add_argument("--conf", default=CONF)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--split", action="store_true",
                        help="also time the model's forward and backward, the compensator's part of each and, within the "
                             "compensator's forward, the fuser's attention on every history frame (frame_attention)")
    parser.add_argument("--channels-last-attention", action="store_true",
                        help="run the fuser's attention on the history frames (frame_attention) on channels-last "
                             "tensors: faster on the CPU, but float results differ in the last digits (not adopted)")
    parser.add_argument("--precision", choices=("32-true", "bf16-mixed"), default="32-true",
                        help="bf16-mixed: forward and losses under CPU autocast to bfloat16, as Lightning's "
                             "trainer.precision=bf16-mixed runs a training step")
    parser.add_argument("--profile", action="store_true",
                        help="also print torch.profiler's table of the timed steps' operators, by self CPU time")
    parser.add_argument("overrides", nargs="*", help="extra config overrides")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    cfg = stage2_config(args.init, args.conf, args.overrides)
    torch.manual_seed(0)
    model = build_model(cfg).train()
    optimiser = adam(model)
    batches = training_batches(cfg, 3)

    if args.channels_last_attention:
        channels_last_attention()
    parts = Parts(model.compensator) if args.split else None

    def step(batch) -> None:
        forward, backward = train_step(model, optimiser, batch, args.precision)
        if parts is not None:
            parts.add("forward", forward)
            parts.add("backward", backward)

    for batch in batches:
        step(batch)
    if parts is not None:
        parts.seconds.clear()
    profiler = torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) if args.profile else None
    start = time.perf_counter()
    with profiler or contextlib.nullcontext():
        for batch in batches:
            step(batch)
    seconds = (time.perf_counter() - start) / len(batches)
    link_steps = 0  # as latcoop.run.callbacks.throughput.link_steps, inline: older checkouts lack it
    for batch in batches:
        tau = batch.tau[batch.neighbour_mask]
        link_steps += int((tau[tau > 0] + batch.history - 1).sum())
    print(
        f"{seconds:.2f} s/step, {batches[0].batch_size / seconds:.2f} samples/s, "
        f"{link_steps / len(batches) / seconds:.1f} link-steps/s ({args.threads} thread(s), {args.precision}; largest tau per batch "
        f"{[int(b.tau.max()) for b in batches]})"
    )
    if parts is not None:
        each = {name: total / len(batches) for name, total in parts.seconds.items()}
        print(f"per step: forward {each['forward']:.2f} s (the compensator {each['compensator forward']:.2f} s, of which "
              f"frame_attention {each.get('frame_attention', 0.0):.2f} s), backward {each['backward']:.2f} s "
              f"(the compensator {each.get('compensator backward', 0.0):.2f} s)")
    if profiler is not None:
        print(profiler.key_averages().table(sort_by="self_cpu_time_total", row_limit=25))


def stage2_config(init: str, conf: str = CONF, overrides: Sequence[str] = ()) -> DictConfig:
    """SyncNet's stage 2 on the trained DiscoNet ``init``: the default world, batches of 8, the exponential channel."""
    with initialize_config_dir(config_dir=str(Path(conf).resolve()), version_base=None):
        return compose("config", overrides=[
            "method=disconet_syncnet", "model=two_stage", f"model.init_from={init}", "channel=exponential",
            "data=default", "data.batch_size=8", *overrides,
        ])


def training_batches(cfg: DictConfig, count: int) -> list:
    """The first ``count`` training batches of ``cfg``'s data module."""
    datamodule = build_datamodule(cfg)
    datamodule.setup("fit")
    loader = iter(datamodule.train_dataloader())
    return [next(loader) for _ in range(count)]


def alternating_seconds(models: Sequence, optimisers: Sequence, batches: list, precision: str, rounds: int = 3) -> list[float]:
    """Mean seconds per training step (train_step: forward, losses, backward) of each of two models
    on the same batches: every batch stepped once by each first (warm feature caches, compilation),
    then ``rounds`` rounds alternating, their order swapped every round, so a load that changes
    during the run weighs on both alike."""
    for batch in batches:
        for which in (0, 1):
            train_step(models[which], optimisers[which], batch, precision)
    seconds = [0.0, 0.0]
    for round_ in range(rounds):
        for batch in batches:
            for which in (0, 1) if round_ % 2 == 0 else (1, 0):
                seconds[which] += sum(train_step(models[which], optimisers[which], batch, precision))
    return [total / (rounds * len(batches)) for total in seconds]


def adam(model: torch.nn.Module) -> torch.optim.Optimizer:
    return torch.optim.Adam([p for p in model.parameters() if p.requires_grad], 1e-3)


def train_step(model, optimiser: torch.optim.Optimizer, batch, precision: str) -> tuple[float, float]:
    """One training step (bf16-mixed: forward and losses under CPU autocast, as Lightning runs it);
    the seconds of its forward (losses included) and of its backward."""
    begin = time.perf_counter()
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bf16-mixed"):
        losses = model._losses(batch, model(batch))
    forward = time.perf_counter()
    optimiser.zero_grad()
    losses["loss"].backward()
    backward = time.perf_counter()
    optimiser.step()
    return forward - begin, backward - forward


def channels_last_attention() -> None:
    """Make the recurrent compensators' ``frame_attention`` hand the attention net NHWC tensors."""
    original = recurrent.frame_attention

    def nhwc(attention_fn, ego, history):
        def on_nhwc(a, b):
            return attention_fn(a.contiguous(memory_format=torch.channels_last), b.contiguous(memory_format=torch.channels_last))

        return original(on_nhwc, ego, history)

    recurrent.frame_attention = nhwc  # the name the recurrent compensators call


class Parts:
    """Wall seconds of a compensator's forward (hooks), its backward (from the gradient reaching
    its output to the last of its parameters' gradients) and, in its forward, ``frame_attention``."""

    def __init__(self, compensator: torch.nn.Module) -> None:
        self.seconds: dict[str, float] = {}
        self.backward_start = self.backward_end = None
        compensator.register_forward_pre_hook(lambda *_: setattr(self, "forward_start", time.perf_counter()))
        compensator.register_forward_hook(self._forward_end)
        for parameter in compensator.parameters():
            if parameter.requires_grad:
                parameter.register_post_accumulate_grad_hook(lambda _: setattr(self, "backward_end", time.perf_counter()))
        original = recurrent.frame_attention

        def timed(*a, **k):
            begin = time.perf_counter()
            out = original(*a, **k)
            self.add("frame_attention", time.perf_counter() - begin)
            return out

        recurrent.frame_attention = timed  # the name the recurrent compensators call

    def add(self, name: str, seconds: float) -> None:
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds
        if name == "backward" and self.backward_start is not None:  # the step's backward has ended
            self.add("compensator backward", self.backward_end - self.backward_start)
            self.backward_start = None

    def _forward_end(self, module, inputs, out) -> None:
        self.add("compensator forward", time.perf_counter() - self.forward_start)
        if out.feature.requires_grad:
            out.feature.register_hook(lambda _: setattr(self, "backward_start", self.backward_start or time.perf_counter()))


if __name__ == "__main__":
    main()
