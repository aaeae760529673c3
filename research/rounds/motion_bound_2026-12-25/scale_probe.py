"""AP on N val batches at a fixed tau: bev_flow's learnt displacement scaled by s (the estimate is
shrunk: median |estimate| / |truth| about 0.6 on moving cars), beside none and the true motion.

    python research/rounds/motion_bound_2026-12-25/scale_probe.py <bev_flow checkpoint> <tau> [overrides]
"""
import os
import sys

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.geometry.warp import target_flow
from latcoop.run.build import build_datamodule, build_model

register_search_path()
ckpt, tau = sys.argv[1], sys.argv[2]
N = int(os.environ.get("N", 10))
SCALES = [float(s) for s in os.environ.get("SCALES", "1.0,1.3,1.6").split(",")]
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=["experiment=bev_flow", "model.init_from=null", "model.freeze=[]", "channel=fixed", f"channel.tau={tau}", *sys.argv[3:]])
model = build_model(cfg).eval()
model.load_state_dict(torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"])
dm = build_datamodule(cfg); dm.setup("validate")
batches = [b for _, b in zip(range(N), dm.val_dataloader())]
original = model.compensator.displacement


def ap(mode, scale=1.0):
    metric = model.metrics["val"]; metric.reset()
    model.pipeline.bypass = mode == "none"
    with torch.no_grad():
        for b in batches:
            if mode == "true":
                tgt, _ = target_flow(b.forward_motion[b.neighbour_mask], (32, 32), 32.0)
                model.compensator.displacement = lambda h, f, e, tgt=tgt: tgt
            else:
                model.compensator.displacement = lambda h, f, e: scale * original(h, f, e)
            metric.update(model.detect(b, model(b)), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = original
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}


print("none", ap("none"), flush=True)
for s in SCALES:
    print(f"learnt x{s}", ap("learnt", s), flush=True)
print("true", ap("true"), flush=True)
