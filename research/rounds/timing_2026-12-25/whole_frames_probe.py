"""What reading the real ages is worth: a checkpoint on the default world with random sensor phases
and a real delay, its compensator handed each link's real age (as latcoop does) or the age rounded
to whole frames (as before sensors had phases). N val batches (default 10).

    python research/rounds/timing_2026-12-25/whole_frames_probe.py <checkpoint> <delay in ms> [overrides]
"""

import os
import sys

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.model.pipelines import intermediate, late
from latcoop.run.build import build_datamodule, build_model

register_search_path()
ckpt, ms = sys.argv[1], float(sys.argv[2])
checkpoint = torch.load(ckpt, map_location="cpu", weights_only=False)
# the checkpoint's own recipe, its weights loaded below (not re-initialised from elsewhere)
recipe = [o for o in checkpoint["latcoop_overrides"] if o.split("=")[0] in ("experiment", "method", "fuser", "compensator")]
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=[*recipe, "model.init_from=null", *sys.argv[3:], "data.timing.phase=random", "channel=fixed",
                                       "channel.continuous=true", f"channel.tau={ms / 200:g}"])
model = build_model(cfg).eval()
model.load_state_dict(checkpoint["state_dict"])
datamodule = build_datamodule(cfg)
datamodule.setup("validate")
batches = [b for _, b in zip(range(int(os.environ.get("N", 10))), datamodule.val_dataloader())]
real = intermediate.link_tau


def ap(whole: bool):
    rounded = lambda batch, compensator: batch.tau[batch.neighbour_mask]  # noqa: E731
    intermediate.link_tau = late.link_tau = rounded if whole else real
    metric = model.metrics["val"]; metric.reset()
    with torch.no_grad():
        for b in batches:
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    intermediate.link_tau = late.link_tau = real
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


print("real ages", ap(False), flush=True)
print("whole frames", ap(True), flush=True)
