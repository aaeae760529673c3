"""Build the model zoo (``latcoop.model.zoo``) from finished benchmark runs.

    python -m latcoop.bench.zoo --runs runs/benchmark     # after make benchmark and make benchmark-objects

Each entry keeps a run's weights, its config and its fit command line (what ``latcoop test``
recomposes), not its optimiser state; checkpoint paths in them become zoo names, so no path of the
training machine ships. Then each entry is tested on the first 2 test batches at tau = 5: the
values the zoo test (tests/foundation/test_zoo.py) checks a fresh install against.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import torch

from latcoop.bench.benchmark import E2E_TRAINER
from latcoop.core.files import atomic_write, atomic_write_text
from latcoop.model.checkpoints import OVERRIDES_KEY, load_checkpoint
from latcoop.model.zoo import FOLDER, PREFIX

# name -> (run folder under --runs, what it is, the results page and run name of its row)
ENTRIES = {
    "single": ("train/single", "the single agent (no collaboration)", "docs/results/benchmark/report.csv", "single"),
    "disconet": ("train/disconet", "DiscoNet, no compensator (`method=disconet`)", "docs/results/benchmark/report.csv", "disconet"),
    "bev_flow": ("train/bev_flow", "DiscoNet + `bev_flow`, two-stage: DiscoNet frozen (`experiment=bev_flow`)",
                 "docs/results/objects/report.csv", "disconet_bev_flow"),
    "finetune_e2e": ("train/finetune_e2e", "DiscoNet fine-tuned under random latency, no compensator (`experiment=finetune_e2e`)",
                     "docs/results/objects/report.csv", "disconet_e2e"),
    "bev_flow_e2e": ("train/bev_flow_e2e", "DiscoNet + `bev_flow` end to end, recommended (`experiment=bev_flow_e2e`)",
                     "docs/results/objects/report.csv", "disconet_bev_flow_e2e"),
    "syncnet_e2e": ("train/syncnet_e2e", "DiscoNet + `syncnet_direct` end to end (`experiment=syncnet_e2e`)",
                    "docs/results/e2e/report.csv", "disconet_syncnet_e2e"),
}
# what the recipe leaves to the user and these runs named (the hardware), for the command that retrains them
HARDWARE = {"syncnet_e2e": E2E_TRAINER}
KEPT = ("epoch", "global_step", "pytorch-lightning_version", "state_dict", "hparams_name", "hyper_parameters", OVERRIDES_KEY)
CHECK = ["channel=fixed", "channel.tau=5", "trainer.limit_test_batches=2", "logger=none"]


def zoo_names(value, folders: dict[str, str]):
    """``value`` with every checkpoint path of a zoo run replaced by that entry's zoo name."""
    if isinstance(value, dict):
        return {k: zoo_names(v, folders) for k, v in value.items()}
    if isinstance(value, list):
        return [zoo_names(v, folders) for v in value]
    if isinstance(value, str) and value.endswith(".ckpt"):
        for folder, name in folders.items():
            if folder in value:  # a bare path, or an override key=path
                key, sep, _ = value.partition("=")
                return f"{key}={PREFIX}{name}" if sep and "/" not in key else f"{PREFIX}{name}"
    return value


def check_values(name: str) -> dict[str, float]:
    """AP of the first 2 test batches at tau = 5, as a fresh install computes them."""
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "latcoop.cli.main", "test", f"ckpt_path={PREFIX}{name}", *CHECK,
                        f"hydra.run.dir={tmp}/run"], check=True, capture_output=True)
        metrics = json.loads((Path(tmp) / "run" / "results.json").read_text())["metrics"]
    return {key: metrics[f"test/{key}"] for key in ("ap@0.5", "ap@0.7")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=Path, default=Path("runs/benchmark"))
    args = parser.parse_args(argv)
    folders = {str((args.runs / run).resolve()): name for name, (run, *_rest) in ENTRIES.items()}
    index = {}
    for name, (run, what, page, row) in ENTRIES.items():
        checkpoint = load_checkpoint(args.runs / run / "checkpoints" / "last.ckpt")
        kept = {key: zoo_names(checkpoint[key], folders) for key in KEPT if key in checkpoint}
        # the command line the run was trained with, as today's recipe needs it said (evaluating
        # recomposes it: the per-process batch is part of what the checkpoint was trained on)
        kept[OVERRIDES_KEY] = [*kept.get(OVERRIDES_KEY, []), *HARDWARE.get(name, [])]
        buffer = io.BytesIO()
        torch.save(kept, buffer)
        atomic_write(FOLDER / f"{name}.ckpt", lambda tmp, data=buffer.getvalue(): tmp.write_bytes(data))
        index[name] = {
            "file": f"{name}.ckpt", "what": what, "bytes": len(buffer.getvalue()),
            "sha256": hashlib.sha256(buffer.getvalue()).hexdigest(),
            "parameters": sum(t.numel() for k, t in kept["state_dict"].items() if not k.endswith(("running_mean", "running_var", "num_batches_tracked"))),
            "trained_by": "latcoop fit " + " ".join(o for o in kept[OVERRIDES_KEY] if not o.startswith(("hydra.", "task="))),
            "row": {"page": page, "run": row},
        }
    atomic_write_text(FOLDER / "zoo.json", json.dumps({"entries": index}, indent=2) + "\n")
    from latcoop.model.zoo import entries

    entries.cache_clear()
    for name in index:
        index[name]["check"] = {"overrides": CHECK, **check_values(name)}
        print(f"{name}: {index[name]['bytes'] / 1e6:.1f} MB, tau 5 on 2 test batches: {index[name]['check']}", flush=True)
    atomic_write_text(FOLDER / "zoo.json", json.dumps({"entries": index}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
