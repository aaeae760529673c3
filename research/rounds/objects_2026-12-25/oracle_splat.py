"""AP@0.5 on N val batches at a fixed tau: DiscoNet (none), bev_flow from a checkpoint, and bev_flow with the true motion."""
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
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=["experiment=bev_flow", "model.init_from=null", "model.freeze=[]", "channel=fixed", f"channel.tau={tau}", *sys.argv[3:]])
model = build_model(cfg).eval()
model.load_state_dict(torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"])
dm = build_datamodule(cfg); dm.setup("validate")
batches = [b for _, b in zip(range(N), dm.val_dataloader())]
def ap(mode):
    metric = model.metrics["val"]; metric.reset()
    model.pipeline.bypass = mode == "none"
    orig = model.compensator.displacement
    with torch.no_grad():
        for b in batches:
            if mode == "true":
                m = b.neighbour_mask
                tgt, _ = target_flow(b.forward_motion[m], (32, 32), 32.0)
                model.compensator.displacement = lambda h, f, e, tgt=tgt: tgt
            out = model(b)
            metric.update(model.detect(b, out), b.gt_boxes, b.gt_mask)
    model.compensator.displacement = orig
    return {k: round(float(v) * 100, 1) for k, v in metric.compute().items() if k in ("ap@0.5", "ap@0.7")}
for mode in ("none", "learnt", "true"):
    print(mode, ap(mode), flush=True)
