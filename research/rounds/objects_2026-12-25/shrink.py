"""Ratio |pred| / |target| and direction error on moving-car cells, 10 val batches, from a checkpoint."""
import os
import sys

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.geometry.warp import target_flow
from latcoop.run.build import build_datamodule, build_model

register_search_path()
ckpt = sys.argv[1]
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=["experiment=bev_flow", "model.init_from=null", "model.freeze=[]", "channel=fixed", "channel.tau=1", *sys.argv[2:]])
model = build_model(cfg).eval()
state = torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"]
model.load_state_dict(state)
dm = build_datamodule(cfg); dm.setup("validate")
ratios, cos, errs, tm = [], [], [], []
with torch.no_grad():
    for i, batch in enumerate(dm.val_dataloader()):
        if i == 10: break
        out = model(batch); m = batch.neighbour_mask
        d = out["estimate"].displacement
        tgt, cov = target_flow(batch.forward_motion[m], (32, 32), 32.0)
        sel = (cov[:, 0] >= 0.5) & (tgt.norm(dim=1) > 0.5)
        p, t = d.permute(0, 2, 3, 1)[sel], tgt.permute(0, 2, 3, 1)[sel]
        ratios.append(p.norm(dim=1) / t.norm(dim=1)); cos.append((p * t).sum(1) / (p.norm(dim=1) * t.norm(dim=1) + 1e-9))
        errs.append((p - t).norm(dim=1) * 2); tm.append(t.norm(dim=1) * 2)
r, c, e, tm = (torch.cat(x) for x in (ratios, cos, errs, tm))
print(f"cells {len(r)}  |target| {tm.mean():.2f} m  ratio median {r.median():.2f}  cos median {c.median():.2f}  error mean {e.mean():.2f} m median {e.median():.2f} m")
