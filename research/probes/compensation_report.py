"""The compensation rounds of 2026-12-17: SyncNet with and without warp, VE and FASE, and the
ceiling (round ``warp``); SyncNet with a cost volume and with flow supervision (round ``motion``);
SyncNet trained end to end with the fuser and head, beside DiscoNet fine-tuned the same way
(round ``e2e``); the one-pass U-Net compensator ``direct``, two-stage and end to end (round
``direct``, 2026-12-21); what the history can tell, as oracles, and ``direct`` trained towards the
traffic extrapolated from it (round ``extrapolated``, 2026-12-21 evening); SyncNet's estimation
and time modulation around ``direct``'s one pass (round ``syncnet_direct``, 2026-12-21 night); the
same SyncNet trained by two CPU processes on a retrained DiscoNet (round ``ddp``, 2026-12-22);
SyncNet plugged, unchanged, into V2VNet and the attention fuser (round ``plugin``, 2026-12-22);
the benchmark's VE, FASE and SyncNet over three seeds (round ``seeds``, 2026-12-22, night); FASE
and SyncNet with a squeeze of their own per branch, over the same seeds (round ``squeeze``,
2026-12-22, afternoon); the paper's Table 1, rows A-F at tau = 1 and 5 (round ``table1``, the same
afternoon); FASE and SyncNet with the fuser computing the attention of their estimate (round
``fuse_attention``) and FASE and SyncNet whose feature branch does not read the attention (round
``attention_input``), both over the same seeds (late afternoon); VE, FASE and SyncNet trained in
bf16-mixed precision beside float32 (round ``bf16``, 2026-12-24); SyncNet with its LSTM on a grid
twice as coarse (round ``stride``, that evening).

It lists the exact commands that made a round's runs; with ``--run`` it first runs those not
finished yet (``latcoop.bench.runner``, as ``make benchmark`` runs its steps: each once the
trainings it reads have finished, a step whose outputs exist reused, each logged under
``<runs>/logs/<round>/``). Then it writes ``<out>/report.md`` (``latcoop report`` of the
evaluations), the recovery and skill tables computed from those results, and the stage-2
learning curves (``stage2_curve.png``).

    python research/probes/compensation_report.py --runs runs --round motion
    python research/probes/compensation_report.py --runs runs --round ddp_long --run    (run what is missing, then report)
    python research/probes/compensation_report.py --runs runs --round motion --plan     (the commands only)

A round's steps ran to completion under ``--run``; the few marked "stopped after" in a name were
stopped by hand when they ran.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shlex
import shutil
import time
from pathlib import Path

from latcoop.bench.presets import COMMON, COMPENSATOR
from latcoop.bench.presets import DETECTOR as BENCH_DETECTOR
from latcoop.bench.runner import run_plan
from latcoop.core.files import atomic_write_text
from latcoop.reporting.learning_curve import learning_curves
from latcoop.reporting.report import collect, write_report

# The oracle rows run research/oracles' callback in the steps' own processes, which inherit this.
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(__file__).resolve().parents[1]), os.environ.get("PYTHONPATH")]))

# The benchmark's own budgets, so this round trains exactly as `make benchmark` does.
DETECTOR = shlex.join([*COMMON, *BENCH_DETECTOR])
TRAIN = shlex.join(["channel=exponential", *COMMON, *COMPENSATOR])


# Round seeds: the compensators of the ablation and the seeds beside the benchmark's own (42). (No
# SyncNet without time modulation: that is FASE exactly, tests/compensators/test_feature_compensators.py.)
SEED_COMPENSATORS = ("syncnet", "ve", "fase")
SEEDS = (43, 44)
# Rounds that train one variant of round seeds' compensators with its seeds (42-44) and test it at
# tau = 5: round -> (the variant's name in run folders, its tag, the override, the compensators).
# squeeze: each branch squeezes its input itself; fuse_attention: the fuser computes the attention of
# the estimated feature itself (as for VE), the estimated one only supervised; attention_input:
# FASE's and SyncNet's feature branch reads F alone (as VE's).
SEED_VARIANTS = {
    "squeeze": ("own", "own_squeeze", "compensator.shared_squeeze=false", ("syncnet", "fase")),
    "fuse_attention": ("own_attention", "own_attention", "compensator.fuse_attention=false", ("syncnet", "fase")),
    "attention_input": ("no_attention_input", "no_attention_input", "compensator.feature_reads_attention=false", ("syncnet", "fase")),
}


# Round stride's variants of SyncNet: name -> overrides.
STRIDE_VARIANTS = {"stride2": "compensator.lstm_stride=2", "stride2_scales1": "compensator.lstm_stride=2 compensator.scales=1"}


def seed_variant_folders(round_name: str, root: str) -> dict[str, str]:
    """A seed-variant round's training folders under ``root``, by run name (``<c>_<variant>_seed<N>``)."""
    variant, _, _, compensators = SEED_VARIANTS[round_name]
    runs = [f"{c}_{variant}_seed{seed}" for seed in (42, *SEEDS) for c in compensators]
    return {run: f"{root}/{run}" for run in runs}


def seeds_sweeps(compensators: tuple[str, ...] = SEED_COMPENSATORS) -> dict[str, str]:
    """Round seeds' test sweeps of DiscoNet and of each compensator's three seeds, to copy in."""
    suffixes = ("", *(f"_{c}{seed}" for c in compensators for seed in ("", *(f"_seed{s}" for s in SEEDS))))
    return {f"disconet{suffix}": f"r11/eval/disconet{suffix}" for suffix in suffixes}
# Round table1: the paper's Table 1 rows (conf/method/table1_<row>.yaml): what each is, the
# compensator it builds, and whether it is the benchmark's own run (rows B, E and F are its VE, FASE
# and SyncNet, the same configs, so their sweeps disconet_<compensator> are copied).
TABLE1 = {
    "a": ("VE, single-scale, time modulation", "ve", False),
    "b": ("VE, pyramid", "ve", True),
    "c": ("VE, pyramid, time modulation", "ve", False),
    "d": ("FASE, single-scale, time modulation", "syncnet", False),
    "e": ("FASE, pyramid", "fase", True),
    "f": ("FASE, pyramid, time modulation (SyncNet)", "syncnet", True),
}
TABLE1_TRAINED = [row for row, (_, _, benchmarks) in TABLE1.items() if not benchmarks]  # trained by round table1

# Where each training ran, per round (the folders of the commands below). Round "warp" (2026-12-17,
# morning): the no-warp SyncNet ran when warp was still off by default, in the benchmark's own
# syncnet folder. Round "motion" (2026-12-17, late morning): the same DiscoNet retrained, SyncNet
# with the cost volume (and, stopped early, with a moving LSTM state or flow supervision), and the
# ceiling of a perfect flow alone.
ROUNDS = {
    "warp": {
        "out": "research/rounds/compensation",
        "eval": "benchmark/eval-full",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet": "diag/syncnet_warp",
            "syncnet_nowarp": "benchmark/train/syncnet",
            "syncnet_motion": "diag/syncnet_warp_motion",
            "ve": "benchmark/train/ve",
            "fase": "benchmark/train/fase",
        },
    },
    "motion": {
        "out": "research/rounds/compensation_motion",
        "eval": "r3/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet_corr2": "r3/syncnet_corr2",
            "syncnet_corr2_ws": "r3/syncnet_corr2_ws",
            "syncnet_corr2_flow": "r3/syncnet_corr2_flow",
            "quick_base": "r3/quick_base",
            "quick_corr2": "r3/quick_corr2",
        },
    },
    # Round "e2e" (2026-12-17, third session): stage 2 also fine-tunes fuser and head (encoder
    # frozen, loaded parts at lr x 0.1), as the paper trains end to end; DiscoNet fine-tuned the
    # same way with no compensator is the fair baseline. DiscoNet's own sweep is round motion's
    # (the same command), linked into this round's eval folder.
    "e2e": {
        "out": "research/rounds/compensation_e2e",
        "eval": "r4/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "disconet_e2e": "r4/disconet_e2e",
            "syncnet_e2e": "r4/syncnet_e2e",
            "syncnet_e2e_h16": "r4/syncnet_e2e_h16",
        },
    },
    # Round "direct" (2026-12-21): the one-pass U-Net compensator (compensator=direct), two-stage and
    # end to end, beside SyncNet by the same two-stage recipe, on the benchmark's DiscoNet (retrained
    # on 2026-12-21 for the bandwidth sweep: its AP differs from the earlier rounds' by up to 0.8).
    "direct": {
        "out": "research/rounds/compensation_direct",
        "eval": "r5/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "disconet_e2e": "r5/disconet_e2e",
            "syncnet": "r5/syncnet",
            "syncnet_e2e": "r5/syncnet_e2e",
            "direct": "r5/direct",
            "direct_e2e": "r5/direct_e2e",
        },
    },
    # Round "extrapolated" (2026-12-21, evening): what can be known from the history, on the same
    # DiscoNet as round direct. Oracles: the motion target, the traffic extrapolated from the k
    # received frames (data.supervision=extrapolated), the true flow with and without erasing the
    # vacated cells, both a cell wider, and the received grid moved before encoding; `direct` trained
    # towards the extrapolated target, two-stage and end to end (and end to end with twice the budget,
    # beside DiscoNet fine-tuned as long without a compensator, and SyncNet by the same recipe).
    # Round direct's sweeps are copied into this round's eval folder (the same runs, one table).
    "extrapolated": {
        "out": "research/rounds/compensation_extrapolated",
        "eval": "r6/eval",
        "copied_round": "direct",
        "copied": {name: "r5/eval/" + name for name in (
            "disconet", "disconet_e2e", "disconet_syncnet", "disconet_syncnet_e2e", "disconet_direct", "disconet_direct_e2e")},
        "folders": {
            "disconet": "benchmark/train/disconet",
            "direct_extrap": "r6/direct_extrap",
            "direct_extrap_e2e": "r6/direct_extrap_e2e",
            "direct_extrap_e2e_800": "r6/direct_extrap_e2e_800",
            "disconet_e2e_800": "r6/disconet_e2e_800",
            "syncnet_extrap_e2e_800": "r6/syncnet_extrap_e2e_800",
        },
    },
    # Round "syncnet_direct" (2026-12-21, night): SyncNet's symbiotic estimation and time modulation
    # around direct's one-pass U-Net (compensator=syncnet_direct), with and without time modulation,
    # by round extrapolated's best recipe (end to end, extrapolated target, 800 steps), and again with
    # another seed (started once the first run's validation curve was in, before its test sweep). Round
    # extrapolated's sweeps of the same recipe are copied in.
    "syncnet_direct": {
        "out": "research/rounds/compensation_syncnet_direct",
        "eval": "r7/eval",
        "copied_round": "extrapolated",
        "copied": {name: "r6/eval/" + name for name in (
            "disconet", "disconet_e2e_800", "disconet_direct_extrap_e2e_800", "disconet_syncnet_extrap_e2e_800")},
        "folders": {
            "disconet": "benchmark/train/disconet",
            "direct_extrap_e2e_800": "r6/direct_extrap_e2e_800",
            "syncnet_extrap_e2e_800": "r6/syncnet_extrap_e2e_800",
            "syncnet_direct_extrap_e2e_800": "r7/syncnet_direct_extrap_e2e_800",
            "syncnet_direct_notm_extrap_e2e_800": "r7/syncnet_direct_notm_extrap_e2e_800",
            "syncnet_direct_seed43_extrap_e2e_800": "r7/syncnet_direct_seed43_extrap_e2e_800",
        },
    },
    # Round "ddp" (2026-12-22): round syncnet_direct's SyncNet (seed 42) by the same recipe and
    # budget, trained by two CPU processes (trainer=ddp_cpu, 4 samples each: the same global batch
    # of 8; BatchNorm over each process's 4) on DiscoNet retrained from a fresh clone by the same
    # command, and evaluated the same way (a DDP test gathers every sample: the AP of one process)
    # at the target latencies only (tau = 0, 5, 10), for the session's time.
    # Round syncnet_direct's runs are not on this machine, so its rows are quoted from its report.
    "ddp": {
        "out": "research/rounds/compensation_ddp",
        "eval": "r8/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet_direct_extrap_e2e_800_ddp": "r8/syncnet_direct_extrap_e2e_800_ddp",
        },
    },
    # Round "ddp_long" (2026-12-22, later): round ddp's SyncNet with 1.5x its budget (1200 steps,
    # the lr dropped after the same three quarters), chosen from round ddp's validation curve (skill
    # and AP still rising at 800 steps), on a DiscoNet retrained from a fresh clone by the benchmark's
    # command (round ddp's runs were lost with that machine). Both sweeps by two processes (a DDP
    # test gathers every sample: the AP of one process), the target latencies first.
    "ddp_long": {
        "out": "research/rounds/compensation_ddp_long",
        "load": "each run alone on this otherwise idle 2-core machine (two processes of 1 thread each, DiscoNet's "
                "training one process of 2 threads), so wall times are timings.",
        "eval": "r10/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            "syncnet_direct_extrap_e2e_1200_ddp": "r10/syncnet_direct_extrap_e2e_1200_ddp",
            "syncnet_direct_seed43_extrap_e2e_1200_ddp": "r10/syncnet_direct_seed43_extrap_e2e_1200_ddp",
            "disconet_e2e_1200_ddp": "r10/disconet_e2e_1200_ddp",
        },
    },
    # Round "plugin" (2026-12-22): the paper's plug-in claim. V2VNet and the attention fuser trained
    # as the benchmark trains its detectors, then SyncNet (the benchmark's form, compensator=syncnet)
    # trained on each frozen detector by the benchmark's two-stage recipe (400 steps), and on round
    # ddp's DiscoNet the same way: does one compensator, unchanged, win back what latency costs other
    # fusers? DiscoNet's own sweep is round ddp's (the same checkpoint and command), copied in.
    "plugin": {
        "out": "research/rounds/compensation_plugin",
        "eval": "r9/eval",
        "copied_round": "ddp",
        "copied": {"disconet": "r8/eval/disconet"},
        "folders": {
            "disconet": "benchmark/train/disconet",
            "attention": "r9/attention",
            "v2vnet": "r9/v2vnet",
            "attention_syncnet": "r9/attention_syncnet",
            "v2vnet_syncnet": "r9/v2vnet_syncnet",
            "disconet_syncnet": "r9/disconet_syncnet",
        },
    },
    # Round "seeds" (2026-12-22, night): is the ablation order at tau = 5 (SyncNet >= FASE >= VE at
    # AP@0.7) resolvable? VE, FASE and SyncNet by the benchmark's two-stage recipe on the DiscoNet of
    # `make benchmark`'s fresh-clone run (its folder moved to runs/bench_fresh), seeds 43 and 44
    # beside that run's seed 42 (its sweeps copied in), each tested at tau = 5.
    "seeds": {
        "out": "research/rounds/compensation_seeds",
        "load": "two runs side by side on this 2-core machine (1 thread each), nothing else running.",
        "eval": "r11/eval",
        "copied_round": "bench_fresh",
        "copied": {f"disconet{suffix}": f"bench_fresh/eval-full/disconet{suffix}" for suffix in ("", *(f"_{c}" for c in SEED_COMPENSATORS))},
        "folders": {
            "disconet": "bench_fresh/train/disconet",
            **{c: f"bench_fresh/train/{c}" for c in SEED_COMPENSATORS},
            **{f"{c}_seed{seed}": f"r11/{c}_seed{seed}" for seed in SEEDS for c in SEED_COMPENSATORS},
        },
    },
    # Round "table1" (2026-12-22, afternoon): rows A, C and D by the benchmark's two-stage recipe on
    # its fresh-clone DiscoNet (seed 42), tested at tau = 1 and 5; rows B, E, F are that benchmark's.
    "table1": {
        "out": "research/rounds/compensation_table1",
        "load": "two runs side by side on this 2-core machine (1 thread each); tests shared it for about a minute.",
        "eval": "r13/eval",
        "copied_round": "bench_fresh",
        "copied": {sweep: f"bench_fresh/eval-full/{sweep}" for sweep in (
            "disconet", *(f"disconet_{c}" for _, c, benchmarks in TABLE1.values() if benchmarks))},
        "folders": {
            "disconet": "bench_fresh/train/disconet",
            **{f"table1_{row}": f"r13/table1_{row}" for row in TABLE1_TRAINED},
        },
    },
    # Round "squeeze" (2026-12-22, afternoon): round seeds found that FASE's attention branch costs
    # AP@0.7 for every seed. Its two branches read one 16-channel squeeze of e, which the attention
    # loss shapes too; here each branch has its own (compensator.shared_squeeze=false), FASE and
    # SyncNet by the same recipe and seeds (42-44), beside round seeds' runs (copied in).
    "squeeze": {
        "out": "research/rounds/compensation_squeeze",
        "load": "two runs side by side on this 2-core machine (1 thread each); tests shared it for about 2 minutes in all.",
        "eval": "r12/eval",
        "copied_round": "seeds",
        "copied": seeds_sweeps(),
        "folders": {"disconet": "bench_fresh/train/disconet", **seed_variant_folders("squeeze", "r12")},
    },
    # Round "fuse_attention" (2026-12-22, late afternoon): round squeeze refuted the shared squeeze.
    # What else separates FASE from VE in training: the fuser weighs FASE's neighbours by the
    # estimated attention, so the detection loss never reaches the feature estimate through the
    # attention network, as it does VE's. Here the fuser computes the attention of the estimate
    # itself (compensator.fuse_attention=false), FASE and SyncNet, seeds 42-44, beside round seeds'.
    "fuse_attention": {
        "out": "research/rounds/compensation_fuse_attention",
        "load": "two runs side by side on this 2-core machine (1 thread each); a one-thread diagnostic (flow_ceiling.py, "
                "at the lowest priority) and a few minutes of tests shared it.",
        "eval": "r14/eval",
        "copied_round": "seeds",
        "copied": seeds_sweeps(),
        "folders": {"disconet": "bench_fresh/train/disconet", **seed_variant_folders("fuse_attention", "r14")},
    },
    # Round "attention_input" (2026-12-22, late afternoon): round fuse_attention refuted the fuser's
    # use of the estimate. What is left that separates FASE's feature estimate from VE's is the
    # input: FASE's feature branch reads W(t) beside F. Here it reads F alone
    # (compensator.feature_reads_attention=false), only the attention branch reads W; FASE, seeds 42-44,
    # then SyncNet the same way (its runs were added to the round after FASE's had been tested).
    "attention_input": {
        "out": "research/rounds/compensation_attention_input",
        "load": "two runs side by side on this 2-core machine (1 thread each); tests shared it for about 10 minutes during "
                "FASE's runs and a fresh-clone `make test` for about 10 minutes during SyncNet's.",
        "eval": "r15/eval",
        "copied_round": "seeds",
        "copied": seeds_sweeps(),
        "folders": {"disconet": "bench_fresh/train/disconet", **seed_variant_folders("attention_input", "r15")},
    },
    # Round "bf16" (2026-12-24, morning): does stage 2 under bf16-mixed precision (CPU autocast, working
    # since this day) train the same compensators as float32? On a DiscoNet trained this session by the
    # benchmark's command (another machine than round seeds': its sweep differs from the benchmark's),
    # VE, FASE and SyncNet by the benchmark's recipe in float32 and bf16-mixed (seeds 42-44 each; float32's
    # 43 and 44 added after the first report), each tested at tau = 5 and 10 in float32.
    "bf16": {
        "out": "research/rounds/compensation_bf16",
        "load": "two runs side by side on this 2-core machine (1 thread each); a 5-second test file shared it once.",
        "eval": "r16/eval",
        "folders": {
            "disconet": "benchmark/train/disconet",
            **{f"{c}_{p}_seed{seed}": f"r16/{c}_{p}_seed{seed}"
               for p in ("fp32", "bf16") for seed in (42, *SEEDS) for c in SEED_COMPENSATORS},
        },
    },
    # Round "stride" (2026-12-24, evening): a cheaper SyncNet (compensator.lstm_stride=2: the LSTM on a
    # grid twice as coarse; with compensator.scales=1 also without the pyramid's coarse level) by round
    # bf16's recipe, seeds 42-44, against round bf16's SyncNet (its sweeps copied, its seed 42 trained again
    # to check that this session's machine gives that round's numbers).
    "stride": {
        "out": "research/rounds/compensation_stride",
        "load": "two runs side by side on this 2-core machine (1 thread each).",
        "eval": "r17/eval",
        "copied_round": "bf16",
        "copied": {name: f"r16/eval/{name}" for name in
                   ("disconet", *(f"disconet_syncnet_bf16_seed{seed}" for seed in (42, *SEEDS)))},
        "folders": {
            "disconet": "benchmark/train/disconet",
            **{f"syncnet_bf16_seed{seed}": f"r16/syncnet_bf16_seed{seed}" for seed in (42, *SEEDS)},
            "syncnet_bf16_rerun_seed42": "r17/syncnet_bf16_rerun_seed42",
            **{f"syncnet_{variant}_bf16_seed{seed}": f"r17/syncnet_{variant}_bf16_seed{seed}"
               for variant in STRIDE_VARIANTS for seed in (42, *SEEDS)},
        },
    },
}

# How the runs shared the machine (a round's "load" says otherwise where they did not).
LOAD = "the runs ran two to four at a time on this 2-core machine (1 thread each), so wall times are indicative only."

# The fusers round plugin trains and plugs SyncNet into, beside DiscoNet (the benchmark's own).
PLUGIN_FUSERS = ("attention", "v2vnet")

# The methods whose loss under latency a recovery is measured against (report.py's method names).
BASE = "bev_unet/disconet+none/anchor"
E2E_BASE = f"{BASE} [e2e]"
E2E_BASE_800 = f"{BASE} [e2e_800]"  # the same, twice the steps (round extrapolated)
# The end-to-end stage 2: encoder frozen, fuser and head fine-tuned at a tenth of the lr.
END_TO_END = "model.freeze=[encoder] model.init_lr_scale=0.1"


def commands(runs: Path, round_name: str = "warp") -> list[tuple[str, str]]:
    """(name, command) of every run a round's report reads, in the order they ran (``runs``: the runs root)."""
    spec = ROUNDS[round_name]
    folder = {name: runs / path for name, path in spec["folders"].items()}
    last = {name: path / "checkpoints" / "last.ckpt" for name, path in folder.items()}
    evaluate = runs / spec["eval"]
    stage2 = f"model=two_stage model.init_from={last['disconet']} {TRAIN}"

    def sweep(name: str, path: Path, taus: str, extra: str = "") -> str:
        return (f"latcoop test -m ckpt_path={path} {extra}channel=fixed channel.tau={taus} logger=none "
                f"hydra.sweep.dir={evaluate / name}")

    train_disconet = ("train-disconet", f"latcoop fit method=disconet {DETECTOR} hydra.run.dir={folder['disconet']}")
    if round_name == "e2e":
        e2e = f"{stage2} {END_TO_END}"
        return [
            train_disconet,
            ("train-disconet_e2e", f"latcoop fit method=disconet {e2e} hydra.run.dir={folder['disconet_e2e']}"),
            ("train-syncnet_e2e", f"latcoop fit method=disconet_syncnet {e2e} compensator.correlation=2 "
             f"hydra.run.dir={folder['syncnet_e2e']}"),
            ("train-syncnet_e2e_h16", f"latcoop fit method=disconet_syncnet {e2e} compensator.hidden=16 "
             f"hydra.run.dir={folder['syncnet_e2e_h16']}"),
            ("test-disconet (round motion's sweep, linked)", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
            ("test-disconet_e2e", sweep("disconet_e2e", last["disconet_e2e"], "0,1,3,5,7,10", "tag=e2e ")),
            ("test-disconet_syncnet_e2e", sweep("disconet_syncnet_e2e", last["syncnet_e2e"], "0,1,3,5,7,10", "tag=e2e_corr2 ")),
            ("test-disconet_syncnet_e2e_h16", sweep("disconet_syncnet_e2e_h16", last["syncnet_e2e_h16"], "0,1,3,5,7,10", "tag=e2e_h16 ")),
            # how good an estimate the frozen DiscoNet needs: the stale map part of the way to the target
            ("test-disconet_oracle_blend", sweep("disconet_oracle_blend", last["disconet"], "5",
                                                 "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=0.25,0.5,0.75 tag=oracle_${callbacks.oracle.mode} data.supervision=motion ")),
        ]
    if round_name == "direct":
        return [
            train_disconet,
            ("train-syncnet", f"latcoop fit method=disconet_syncnet {stage2} hydra.run.dir={folder['syncnet']}"),
            ("train-disconet_e2e", f"latcoop fit method=disconet {stage2} {END_TO_END} hydra.run.dir={folder['disconet_e2e']}"),
            ("train-syncnet_e2e", f"latcoop fit method=disconet_syncnet {stage2} {END_TO_END} hydra.run.dir={folder['syncnet_e2e']}"),
            ("train-direct", f"latcoop fit method=disconet_direct {stage2} hydra.run.dir={folder['direct']}"),
            ("train-direct_e2e", f"latcoop fit method=disconet_direct {stage2} {END_TO_END} hydra.run.dir={folder['direct_e2e']}"),
            ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
            ("test-disconet_syncnet", sweep("disconet_syncnet", last["syncnet"], "0,1,3,5,7,10")),
            ("test-disconet_e2e", sweep("disconet_e2e", last["disconet_e2e"], "0,1,3,5,7,10", "tag=e2e ")),
            ("test-disconet_syncnet_e2e", sweep("disconet_syncnet_e2e", last["syncnet_e2e"], "0,1,3,5,7,10", "tag=e2e ")),
            ("test-disconet_direct", sweep("disconet_direct", last["direct"], "0,1,3,5,7,10")),
            ("test-disconet_direct_e2e", sweep("disconet_direct_e2e", last["direct_e2e"], "0,1,3,5,7,10", "tag=e2e ")),
        ]
    extrap = "data.supervision=extrapolated"
    twice = "trainer.max_epochs=16 'model.lr_milestones=[12]'"  # 800 steps, the lr dropped after 600
    thrice = "trainer.max_epochs=24 'model.lr_milestones=[18]'"  # 1200 steps, the lr dropped after 900
    ddp = "trainer=ddp_cpu"
    two_processes = f"{ddp} data.batch_size=4"  # the same global batch of 8
    copied = [(f"test-{name} (round {spec['copied_round']}'s sweep, copied)",
               f"cp -r {runs / path} {evaluate / name}") for name, path in spec.get("copied", {}).items()]
    if round_name == "plugin":
        detectors = [(f"train-{fuser}", f"latcoop fit method={fuser} {DETECTOR} hydra.run.dir={folder[fuser]}")
                     for fuser in PLUGIN_FUSERS]
        # V2VNet's stage 2 ran on two processes (4 samples each, the same global batch of 8) and its
        # sweeps at the target latency only, to fit the session: V2VNet trains 3.5x slower than the attention fuser
        ddp = {"attention": "", "disconet": "", "v2vnet": " trainer=ddp_cpu data.batch_size=4"}
        taus = {"attention": ("0,5,10", "5,10"), "v2vnet": ("0,5", "5")}
        two_stage = [(f"train-{fuser}_syncnet", f"latcoop fit method={fuser}_syncnet model=two_stage "
                      f"model.init_from={last[fuser]} {TRAIN}{ddp[fuser]} hydra.run.dir={folder[fuser + '_syncnet']}")
                     for fuser in (*PLUGIN_FUSERS, "disconet")]
        sweeps = [entry for fuser in PLUGIN_FUSERS for entry in (
            (f"test-{fuser}", sweep(fuser, last[fuser], taus[fuser][0])),
            # at tau = 0 every compensator passes the received map through (tested), so no sweep there
            (f"test-{fuser}_syncnet", sweep(f"{fuser}_syncnet", last[f"{fuser}_syncnet"], taus[fuser][1])))]
        return [train_disconet, *detectors, *two_stage, *copied, *sweeps,
                ("test-disconet_syncnet", sweep("disconet_syncnet", last["disconet_syncnet"], "5,10"))]
    if round_name == "ddp":
        recipe = f"{stage2} {END_TO_END} {extrap} {twice} {two_processes}"
        return [
            train_disconet,
            ("train-syncnet_direct_extrap_e2e_800_ddp", f"latcoop fit method=disconet_syncnet_direct {recipe} "
             f"hydra.run.dir={folder['syncnet_direct_extrap_e2e_800_ddp']}"),
            ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
            ("test-disconet_syncnet_direct_extrap_e2e_800_ddp", sweep("disconet_syncnet_direct_extrap_e2e_800_ddp",
                                                                      last["syncnet_direct_extrap_e2e_800_ddp"], "0,5,10",
                                                                      f"tag=e2e_extrap_800_ddp {ddp} ")),
        ]
    if round_name == "seeds":
        trainings = [(f"train-{c}_seed{seed}", f"latcoop fit method=disconet_{c} {stage2} seed={seed} "
                      f"hydra.run.dir={folder[f'{c}_seed{seed}']}") for seed in SEEDS for c in SEED_COMPENSATORS]
        sweeps = [(f"test-disconet_{c}_seed{seed}", sweep(f"disconet_{c}_seed{seed}", last[f"{c}_seed{seed}"], "5", f"tag=seed{seed} "))
                  for seed in SEEDS for c in SEED_COMPENSATORS]
        return [train_disconet, *trainings, *copied, *sweeps]
    if round_name == "table1":
        trainings = [(f"train-table1_{row}", f"latcoop fit method=table1_{row} {stage2} hydra.run.dir={folder[f'table1_{row}']}")
                     for row in TABLE1_TRAINED]
        sweeps = [(f"test-disconet_table1_{row}", sweep(f"disconet_table1_{row}", last[f"table1_{row}"], "1,5", f"tag=row_{row} "))
                  for row in TABLE1_TRAINED]
        return [train_disconet, *trainings, *copied, *sweeps]
    if round_name in SEED_VARIANTS:
        variant, tag, override, compensators = SEED_VARIANTS[round_name]
        trained = [(f"{c}_{variant}_seed{seed}", c, seed) for seed in (42, *SEEDS) for c in compensators]
        trainings = [(f"train-{run}", f"latcoop fit method=disconet_{c} {stage2} {override} seed={seed} hydra.run.dir={folder[run]}")
                     for run, c, seed in trained]
        sweeps = [(f"test-disconet_{run}", sweep(f"disconet_{run}", last[run], "5", f"tag={tag}_seed{seed} "))
                  for run, _, seed in trained]
        return [train_disconet, *trainings, *copied, *sweeps]
    if round_name == "bf16":
        # float32's seeds 43 and 44 were added to the round after its first report (to size bf16's cost at tau = 10)
        trained = [(f"{c}_fp32_seed42", c, "32-true", 42) for c in SEED_COMPENSATORS]
        trained += [(f"{c}_bf16_seed{seed}", c, "bf16-mixed", seed) for seed in (42, *SEEDS) for c in SEED_COMPENSATORS]
        trained += [(f"{c}_fp32_seed{seed}", c, "32-true", seed) for seed in SEEDS for c in SEED_COMPENSATORS]
        trainings = [(f"train-{run}", f"latcoop fit method=disconet_{c} {stage2} trainer.precision={precision} seed={seed} "
                      f"hydra.run.dir={folder[run]}") for run, c, precision, seed in trained]
        sweeps = [(f"test-disconet_{run}", sweep(f"disconet_{run}", last[run], "5,10", f"tag={run.partition('_')[2]} "))
                  for run, *_ in trained]
        return [train_disconet, ("test-disconet", sweep("disconet", last["disconet"], "0,5,10")), *trainings, *sweeps]
    if round_name == "stride":
        bf16 = "trainer.precision=bf16-mixed"
        trained = [("syncnet_bf16_rerun_seed42", "", 42)]
        trained += [(f"syncnet_{variant}_bf16_seed{seed}", override, seed)
                    for seed in (42, *SEEDS) for variant, override in STRIDE_VARIANTS.items()]
        trainings = [(f"train-{run}", f"latcoop fit method=disconet_syncnet {stage2} {bf16} {override}{' ' if override else ''}"
                      f"seed={seed} hydra.run.dir={folder[run]}") for run, override, seed in trained]
        sweeps = [(f"test-disconet_{run}", sweep(f"disconet_{run}", last[run], "5,10", f"tag={run.partition('_')[2]} "))
                  for run, *_ in trained]
        return [*copied, *trainings, *sweeps]
    if round_name == "ddp_long":
        budget = f"{thrice} {two_processes}"
        per_seed = []
        # seed 43 was decided before any test sweep of seed 42 (a second sample of the recipe)
        for name, suffix, seed in (("syncnet_direct_extrap_e2e_1200_ddp", "", ""),
                                   ("syncnet_direct_seed43_extrap_e2e_1200_ddp", "_seed43", " seed=43")):
            tag = f"tag=e2e_extrap_1200_ddp{suffix} {ddp} "
            per_seed += [
                (f"train-{name}", f"latcoop fit method=disconet_syncnet_direct {stage2} {END_TO_END} {extrap} {budget}{seed} "
                 f"hydra.run.dir={folder[name]}"),
                (f"test-disconet_{name} (the target latencies)", sweep(f"disconet_{name}", last[name], "5,10", tag)),
                (f"test-disconet_{name}", sweep(f"disconet_{name}", last[name], "0,1,3,7", tag)),
            ]
        # the fair baseline: the same fine-tuning under latency, no compensator (so no feature target)
        baseline = [
            ("train-disconet_e2e_1200_ddp (the same fine-tuning, no compensator)",
             f"latcoop fit method=disconet {stage2} {END_TO_END} {budget} hydra.run.dir={folder['disconet_e2e_1200_ddp']}"),
            ("test-disconet_e2e_1200_ddp", sweep("disconet_e2e_1200_ddp", last["disconet_e2e_1200_ddp"], "0,1,3,5,7,10",
                                                 f"tag=e2e_1200_ddp {ddp} ")),
        ]
        return [train_disconet, ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10", f"{ddp} ")),
                *per_seed, *baseline]
    if round_name == "syncnet_direct":
        recipe = f"{stage2} {END_TO_END} {extrap} {twice}"
        return [
            train_disconet,
            # the two runs of round extrapolated this round compares with, as they were made there
            *[(f"{name} (round extrapolated)", command) for name, command in commands(runs, "extrapolated")
              if name.split()[0] in ("train-direct_extrap_e2e_800", "train-syncnet_extrap_e2e_800")],
            ("train-syncnet_direct_extrap_e2e_800", f"latcoop fit method=disconet_syncnet_direct {recipe} "
             f"hydra.run.dir={folder['syncnet_direct_extrap_e2e_800']}"),
            ("train-syncnet_direct_notm_extrap_e2e_800 (no time modulation)", f"latcoop fit method=disconet_syncnet_direct "
             f"compensator.time_modulation=false {recipe} hydra.run.dir={folder['syncnet_direct_notm_extrap_e2e_800']}"),
            ("train-syncnet_direct_seed43_extrap_e2e_800 (another seed)", f"latcoop fit method=disconet_syncnet_direct {recipe} "
             f"seed=43 hydra.run.dir={folder['syncnet_direct_seed43_extrap_e2e_800']}"),
            *copied,
            ("test-disconet_syncnet_direct_extrap_e2e_800", sweep("disconet_syncnet_direct_extrap_e2e_800", last["syncnet_direct_extrap_e2e_800"],
                                                                  "0,1,3,5,7,10", "tag=e2e_extrap_800 ")),
            ("test-disconet_syncnet_direct_notm_extrap_e2e_800", sweep("disconet_syncnet_direct_notm_extrap_e2e_800",
                                                                       last["syncnet_direct_notm_extrap_e2e_800"], "0,1,3,5,7,10", "tag=e2e_extrap_800_notm ")),
            ("test-disconet_syncnet_direct_seed43_extrap_e2e_800", sweep("disconet_syncnet_direct_seed43_extrap_e2e_800",
                                                                         last["syncnet_direct_seed43_extrap_e2e_800"], "0,1,3,5,7,10",
                                                                         "tag=e2e_extrap_800_seed43 ")),
        ]
    if round_name == "extrapolated":
        return [
            train_disconet,
            ("train-direct_extrap", f"latcoop fit method=disconet_direct {stage2} {extrap} hydra.run.dir={folder['direct_extrap']}"),
            ("train-direct_extrap_e2e", f"latcoop fit method=disconet_direct {stage2} {END_TO_END} {extrap} "
             f"hydra.run.dir={folder['direct_extrap_e2e']}"),
            ("train-direct_extrap_e2e_800 (twice the budget)", f"latcoop fit method=disconet_direct {stage2} {END_TO_END} {extrap} "
             f"{twice} hydra.run.dir={folder['direct_extrap_e2e_800']}"),
            ("train-disconet_e2e_800 (its fair baseline: the same fine-tuning, no compensator)",
             f"latcoop fit method=disconet {stage2} {END_TO_END} {twice} "
             f"hydra.run.dir={folder['disconet_e2e_800']}"),
            ("train-syncnet_extrap_e2e_800 (SyncNet by the same recipe)", f"latcoop fit method=disconet_syncnet {stage2} {END_TO_END} {extrap} "
             f"{twice} hydra.run.dir={folder['syncnet_extrap_e2e_800']}"),
            *copied,
            ("test-disconet_oracle_motion", sweep("disconet_oracle_motion", last["disconet"], "1,3,5,7,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=target tag=oracle_${callbacks.oracle.mode} data.supervision=motion ")),
            ("test-disconet_oracle_extrapolated", sweep("disconet_oracle_extrapolated", last["disconet"], "1,3,5,7,10", f"+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=target tag=oracle_${{callbacks.oracle.mode}} {extrap} ")),
            ("test-disconet_oracle_flow", sweep("disconet_oracle_flow", last["disconet"], "1,5,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=flow +data.motion_flow=true tag=oracle_${callbacks.oracle.mode} ")),
            ("test-disconet_oracle_flow_erase", sweep("disconet_oracle_flow_erase", last["disconet"], "1,5,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=flow_erase +data.motion_flow=true tag=oracle_${callbacks.oracle.mode} ")),
            ("test-disconet_oracle_flow_wide", sweep("disconet_oracle_flow_wide", last["disconet"], "1,5,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=flow_wide +data.motion_flow=true tag=oracle_${callbacks.oracle.mode} ")),
            ("test-disconet_oracle_grid_flow", sweep("disconet_oracle_grid_flow", last["disconet"], "1,5,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=grid_flow +data.motion_flow=true tag=oracle_${callbacks.oracle.mode} ")),
            ("test-disconet_direct_extrap", sweep("disconet_direct_extrap", last["direct_extrap"], "0,1,3,5,7,10", "tag=extrap ")),
            ("test-disconet_direct_extrap_e2e", sweep("disconet_direct_extrap_e2e", last["direct_extrap_e2e"], "0,1,3,5,7,10", "tag=e2e_extrap ")),
            ("test-disconet_direct_extrap_e2e_800", sweep("disconet_direct_extrap_e2e_800", last["direct_extrap_e2e_800"], "0,1,3,5,7,10",
                                                          "tag=e2e_extrap_800 ")),
            ("test-disconet_e2e_800", sweep("disconet_e2e_800", last["disconet_e2e_800"], "0,1,3,5,7,10", "tag=e2e_800 ")),
            ("test-disconet_syncnet_extrap_e2e_800", sweep("disconet_syncnet_extrap_e2e_800", last["syncnet_extrap_e2e_800"], "0,1,3,5,7,10",
                                                           "tag=e2e_extrap_800 ")),
        ]
    if round_name == "motion":
        corr = "compensator.correlation=2"
        # the A/B of the cost volume: 100 steps on DiscoNet's epoch-1 checkpoint (best-000.ckpt, copied)
        quick = (f"model=two_stage model.init_from={runs / 'r3' / 'disconet_e1.ckpt'} channel=exponential "
                 f"{shlex.join(COMMON)} trainer.max_epochs=2 trainer.limit_train_batches=50 trainer.limit_val_batches=6")
        return [
            ("train-quick_base", f"latcoop fit method=disconet_syncnet {quick} hydra.run.dir={folder['quick_base']}"),
            ("train-quick_corr2", f"latcoop fit method=disconet_syncnet {quick} {corr} hydra.run.dir={folder['quick_corr2']}"),
            train_disconet,
            ("train-syncnet_corr2", f"latcoop fit method=disconet_syncnet {stage2} {corr} hydra.run.dir={folder['syncnet_corr2']}"),
            ("train-syncnet_corr2_ws (stopped after 150 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} {corr} "
             f"compensator.warp_state=true hydra.run.dir={folder['syncnet_corr2_ws']}"),
            ("train-syncnet_corr2_flow (stopped after 200 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} {corr} "
             f"model.flow_weight=1.0 hydra.run.dir={folder['syncnet_corr2_flow']}"),
            ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
            ("test-disconet_syncnet_corr2", sweep("disconet_syncnet_corr2", last["syncnet_corr2"], "1,3,5,7,10", "tag=corr2 ")),
            ("test-disconet_oracle_flow", sweep("disconet_oracle_flow", last["disconet"], "1,5,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=flow +data.motion_flow=true tag=oracle_${callbacks.oracle.mode} ")),
        ]
    return [
        train_disconet,
        ("train-syncnet_nowarp", f"latcoop fit method=disconet_syncnet {stage2} compensator.warp=false hydra.run.dir={folder['syncnet_nowarp']}"),
        ("train-syncnet", f"latcoop fit method=disconet_syncnet {stage2} hydra.run.dir={folder['syncnet']}"),
        ("train-syncnet_motion (stopped after 200 of 400 steps)", f"latcoop fit method=disconet_syncnet {stage2} data.supervision=motion hydra.run.dir={folder['syncnet_motion']}"),
        ("train-ve", f"latcoop fit method=disconet_ve {stage2} hydra.run.dir={folder['ve']}"),
        ("train-fase", f"latcoop fit method=disconet_fase {stage2} hydra.run.dir={folder['fase']}"),
        ("test-disconet", sweep("disconet", last["disconet"], "0,1,3,5,7,10")),
        ("test-disconet_syncnet", sweep("disconet_syncnet", last["syncnet"], "0,1,3,5,7,10")),
        ("test-disconet_syncnet_nowarp", sweep("disconet_syncnet_nowarp", last["syncnet_nowarp"], "0,1,3,5,7,10", "tag=nowarp ")),
        ("test-disconet_oracle_motion", sweep("disconet_oracle_motion", last["disconet"], "1,3,5,7,10", "+callbacks.oracle._target_=oracles.Oracle +callbacks.oracle.mode=target tag=oracle_${callbacks.oracle.mode} data.supervision=motion ")),
        ("test-disconet_ve", sweep("disconet_ve", last["ve"], "1,5")),
        ("test-disconet_fase", sweep("disconet_fase", last["fase"], "1,5")),
    ]


def recovery_table(rows: list[dict], base: str = BASE) -> str:
    """AP@0.5 per method and tau, with recovery = (method - base) / (base at 0 - base); ``base``:
    the method whose loss is measured (DiscoNet, or DiscoNet fine-tuned under latency)."""
    ap = {(r["method"], r["latency"]): r for r in rows}
    taus = sorted({r["latency"] for r in rows if r["method"] == base})
    methods = sorted({r["method"] for r in rows}, key=lambda m: (m != base, m))
    lines = [
        "| method | " + " | ".join(f"tau = {t:g}" for t in taus) + " |",
        "|---|" + "---:|" * len(taus),
    ]
    for method in methods:
        cells = []
        for tau in taus:
            row = ap.get((method, tau))
            if row is None:
                cells.append("")
                continue
            cell = f"{100 * row['ap@0.5']:.1f}"
            if method != base and tau > 0 and (base, tau) in ap and (base, 0) in ap:
                lost = ap[base, 0]["ap@0.5"] - ap[base, tau]["ap@0.5"]
                cell += f" ({100 * (row['ap@0.5'] - ap[base, tau]['ap@0.5']) / lost:.0f} %)"
            if row.get("skill_moving") == row.get("skill_moving"):
                cell += f" s={row['skill_moving']:.2f}"
            cells.append(cell)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def per_fuser_tables(rows: list[dict]) -> list[str]:
    """Round plugin's recovery tables: one per fuser with runs, against that fuser without a compensator."""
    tables = []
    for fuser in ("disconet", *PLUGIN_FUSERS):
        own = [r for r in rows if r["method"].startswith(f"bev_unet/{fuser}+")]
        if own:
            tables.append(recovery_table(own, f"bev_unet/{fuser}+none/anchor"))
    return tables


def confidence_table(rows: list[dict]) -> str:
    """Time modulation's mean confidence M on all, moving and static cells per method and tau
    (runs evaluated before M was split by region are left out)."""
    rows = [r for r in rows if r.get("confidence_moving") == r.get("confidence_moving") and r["latency"] > 0]
    if not rows:
        return ""
    lines = ["| method | tau | M (all cells) | M (moving cells) | M (static cells) |", "|---|---:|---:|---:|---:|"]
    lines += [f"| {r['method']} | {r['latency']:g} | {r['confidence']:.3f} | {r['confidence_moving']:.3f} | {r['confidence_static']:.3f} |"
              for r in sorted(rows, key=lambda r: (r["method"], r["latency"]))]
    return "\n".join(lines) + "\n"


def seed_table(rows: list[dict], tau: float = 5) -> str:
    """Per compensator (and variant) at ``tau``: AP@0.7 and AP@0.5 of each seed (42: the untagged
    run, else the seed its ``[<variant>_seedN]`` tag names), their mean and range, and the mean skill
    on moving cells (round seeds)."""
    lines = ["| compensator | seeds | AP@0.7 per seed | AP@0.7 mean (range) | AP@0.5 per seed | AP@0.5 mean (range) | skill (moving), mean |",
             "|---|---|---|---:|---|---:|---:|"]
    groups: dict[tuple[int, str], list[tuple[int, dict]]] = {}  # (compensator's place, variant) -> (seed, row)
    for r in rows:
        place = next((i for i, c in enumerate(SEED_COMPENSATORS) if f"+{c}/" in r["method"]), None)
        if r["latency"] != tau or place is None:
            continue
        variant, _, seed = r["method"].partition("[")[2].rstrip("]").rpartition("seed")
        groups.setdefault((place, variant.rstrip("_")), []).append((int(seed) if seed else 42, r))
    for (place, variant), runs in sorted(groups.items()):
        runs.sort(key=lambda run: run[0])
        name = SEED_COMPENSATORS[place] + (f" ({variant})" if variant else "")
        cells = [", ".join(str(seed) for seed, _ in runs)]
        for metric in ("ap@0.7", "ap@0.5"):
            values = [100 * r[metric] for _, r in runs]
            cells += [" / ".join(f"{v:.1f}" for v in values),
                      f"{sum(values) / len(values):.1f} ({min(values):.1f}-{max(values):.1f})"]
        cells.append(f"{sum(r['skill_moving'] for _, r in runs) / len(runs):.3f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table1_table(rows: list[dict]) -> str:
    """The paper's Table 1 on this world: per row, AP@0.5 and AP@0.7 at tau = 1 and 5 and the skill
    on moving cells at tau = 5 (rows B, E, F: the untagged VE, FASE and SyncNet runs; A, C, D: the
    runs tagged ``row_<row>``), under DiscoNet with no compensator."""
    by = {(r["method"], r["latency"]): r for r in rows}
    lines = ["| row | estimator | AP@0.5 tau = 1 | AP@0.5 tau = 5 | AP@0.7 tau = 1 | AP@0.7 tau = 5 | skill (moving) tau = 5 |",
             "|---|---|---:|---:|---:|---:|---:|"]
    entries = [("-", "none (DiscoNet)", BASE)]
    entries += [(row.upper(), what, f"bev_unet/disconet+{compensator}/anchor" + ("" if benchmarks else f" [row_{row}]"))
                for row, (what, compensator, benchmarks) in TABLE1.items()]
    for row, what, method in entries:
        cells = []
        for metric, tau in (("ap@0.5", 1), ("ap@0.5", 5), ("ap@0.7", 1), ("ap@0.7", 5), ("skill_moving", 5)):
            r = by.get((method, tau))
            value = None if r is None else r.get(metric)
            cells.append("" if value is None or value != value else
                         (f"{value:.2f}" if metric.startswith("skill") else f"{100 * value:.1f}"))
        lines.append(f"| {row} | {what} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def run(plan: list[tuple[str, str]], logs: Path, jobs: int) -> None:
    """Run a round's steps not finished yet: its copies of other rounds' sweeps first (they read no
    step of this round), then its ``latcoop`` commands by the benchmark's runner."""
    steps = []
    for name, command in plan:
        words = shlex.split(command)
        if words[:2] == ["cp", "-r"]:
            source, target = map(Path, words[2:])
            if not target.exists():
                if not source.is_dir():
                    raise SystemExit(f"{name}: {source} does not exist; it is made by the round this step names "
                                     "(run that round first, or restore its runs folder).")
                shutil.copytree(source, target)
        else:
            # a file name of the step's name: "test-x (the target latencies)" -> test-x_the_target_latencies
            steps.append((re.sub(r"[^\w.=-]+", "_", name).strip("_"), words[1:]))
    run_plan(lambda: steps, logs, jobs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs"), help="the runs root (LATCOOP_RUNS)")
    parser.add_argument("--round", choices=sorted(ROUNDS), default="motion", help="which round's runs")
    parser.add_argument("--out", type=Path, default=None, help="default: the round's folder under docs/results/")
    parser.add_argument("--plan", action="store_true", help="print the commands and stop")
    parser.add_argument("--run", action="store_true", help="first run the round's steps not finished yet")
    parser.add_argument("--jobs", type=int, default=1, help="with --run: steps side by side (threads: cores / jobs)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: at least 1 step must run at a time")
    spec = ROUNDS[args.round]
    args.out = args.out or Path(spec["out"])
    plan = commands(args.runs.resolve(), args.round)
    if args.plan:
        print("\n".join(f"{name}\t{command}" for name, command in plan))
        return 0
    if args.run:
        run(plan, args.runs / "logs" / args.round, args.jobs)
    args.out.mkdir(parents=True, exist_ok=True)
    evaluate = args.runs / spec["eval"]
    write_report(evaluate, args.out)
    rows = collect(evaluate)
    detectors = {"disconet", *(PLUGIN_FUSERS if args.round == "plugin" else ())}  # trained without a stage 2
    curves = learning_curves({n: args.runs / path for n, path in spec["folders"].items() if n not in detectors}, args.out)
    walls = {r["run"]: json.loads((evaluate / r["run"] / "results.json").read_text()).get("wall_s") for r in rows}
    text = [
        f"# Compensation round `{args.round}` (generated by research/probes/compensation_report.py --round {args.round})",
        "",
        f"Written {time.strftime('%Y-%m-%d %H:%M')} on {platform.node()} ({platform.machine()}); {spec.get('load', LOAD)}",
        "",
        "## AP@0.5 on the test split, fixed tau on every link (recovery of "
        f"{'each fuser' if args.round == 'plugin' else 'DiscoNet'}'s loss in brackets, s = skill on moving cells)",
        "",
        *(per_fuser_tables(rows) if args.round == "plugin" else [recovery_table(rows)]),
        *([f"Recovery against DiscoNet fine-tuned the same way with no compensator (`{E2E_BASE}`), the fair baseline "
           "of an end-to-end stage 2:", "", recovery_table(rows, E2E_BASE)] if args.round in ("e2e", "direct", "extrapolated") else []),
        *([f"Recovery against DiscoNet fine-tuned for 800 steps with no compensator (`{E2E_BASE_800}`), the fair baseline "
           "of the 800-step end-to-end run:", "", recovery_table(rows, E2E_BASE_800)] if args.round in ("extrapolated", "syncnet_direct") else []),
        *(["## The ablation over seeds at tau = 5 (AP in %; skill on moving cells)", "", seed_table(rows)] if args.round in ("seeds", "bf16", "stride", *SEED_VARIANTS) else []),
        *(["## The same at tau = 10", "", seed_table(rows, tau=10)] if args.round in ("bf16", "stride") else []),
        *(["## The paper's Table 1 on this world (AP in %)", "", table1_table(rows)] if args.round == "table1" else []),
        "Full table (AP@0.3/0.5/0.7, skill, confidence M, AP by distance): [report.md](report.md), [report.csv](report.csv).",
        "",
        *(["## Time modulation's confidence M by region (0: keep the stale map, 1: take the estimate)", "", confidence]
          if (confidence := confidence_table(rows)) else []),
        "## Stage-2 learning curves (validation: 6 batches at the training latency, every 50 steps)",
        "",
        curves["markdown"] or "(no curves found)",
        "![stage-2 curves](stage2_curve.png)" if curves["plot"] else "",
        "",
        "## Commands",
        "",
        *[f"- {name}: `{command}`" for name, command in plan],
        "",
        "## Wall time of each evaluation (s)",
        "",
        *[f"- {run}: {wall}" for run, wall in sorted(walls.items())],
        "",
    ]
    atomic_write_text(args.out / "benchmark.md", "\n".join(text))
    print(f"wrote {args.out / 'benchmark.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
