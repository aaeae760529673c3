"""late + kalman (heading off / on) AP on N val batches at fixed taus, on the single-agent checkpoint."""
import os
import sys

import torch
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.run.build import build_datamodule, build_model

register_search_path()
N = int(os.environ.get("N", 10))
ckpt = os.environ["SINGLE"]
state = torch.load(ckpt, map_location="cpu", weights_only=False)["state_dict"]
for tau in (1, 3, 5):
    for label, extra in (("late", ["method=late"]), ("kalman", ["method=late_kalman"]), ("kalman+heading", ["method=late_kalman", "compensator.heading=true"]),
                         ("kalman+heading q1", ["method=late_kalman", "compensator.heading=true", "compensator.process_noise=1.0"])):
        with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
            cfg = compose("config", overrides=[*extra, "channel=fixed", f"channel.tau={tau}", "data.batch_size=8"])
        model = build_model(cfg).eval(); model.load_state_dict(state)
        dm = build_datamodule(cfg); dm.setup("validate")
        metric = model.metrics["val"]; metric.reset()
        with torch.no_grad():
            for _, b in zip(range(N), dm.val_dataloader()):
                metric.update(model.detect(b), b.gt_boxes, b.gt_mask)
        r = metric.compute(); print(tau, label, round(100 * float(r["ap@0.5"]), 1), round(100 * float(r["ap@0.7"]), 1), flush=True)
