"""Can the estimator fit one training batch? The motion loss every 10 of STEPS (60) steps (Adam at model.lr)."""
import os
import sys
import time

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.geometry.warp import target_flow
from latcoop.run.build import build_datamodule, build_model

register_search_path()
overrides = sys.argv[1:]
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=["experiment=bev_flow", "model.init_from=" + os.environ["DISCONET"], *overrides])
model = build_model(cfg)
dm = build_datamodule(cfg); dm.prepare_data(); dm.setup("fit")
batch = next(iter(dm.train_dataloader()))
mask = batch.neighbour_mask
fm = batch.forward_motion[mask]
tgt, cov = target_flow(fm, (32, 32), 32.0)
car = cov[:, 0] > 0.25
print("links", int(mask.sum()), "tau", batch.tau[mask].tolist())
print("car cells", int(car.sum()), "mean |target| cells on car cells", float(tgt.norm(dim=1)[car].mean()))
model.train()
opt = torch.optim.Adam([p for p in model.compensator.parameters() if p.requires_grad], lr=float(cfg.model.lr))
t0 = time.time()
for step in range(int(__import__("os").environ.get("STEPS", 60))):
    out = model(batch); losses = model._losses(batch, out)
    opt.zero_grad(); losses["loss"].backward(); opt.step()
    if step % 10 == 0: print(step, float(losses["motion"]), f"{time.time()-t0:.0f}s", flush=True)
