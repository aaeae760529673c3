"""How well constant velocity (the true velocity at t - tau) predicts a car's position at t: the floor
of any estimator that, like a sender, cannot know tau. Val split, moving cars (>= 1 m/s)."""
import numpy as np
from hydra import compose, initialize_config_dir

from latcoop.core.searchpath import conf_root, register_search_path
from latcoop.run.build import build_datamodule

register_search_path()
with initialize_config_dir(config_dir=str(conf_root()), version_base=None):
    cfg = compose("config", overrides=["data=default"])
dm = build_datamodule(cfg)
scenes = dm.load_split("val")
for tau in (1, 3, 5, 10):
    errs = []
    for sc in scenes:
        b = sc["car_boxes"].astype(np.float64)  # [T, N, 5]
        for t in range(12, b.shape[0]):
            then, prev, now = b[t - tau, :, :2], b[t - tau - 1, :, :2], b[t, :, :2]
            speed = np.linalg.norm(now - then, axis=1) / (tau * 0.2)
            pred = then + tau * (then - prev)
            e = np.linalg.norm(pred - now, axis=1)[speed >= 1]
            errs.append(e)
    e = np.concatenate(errs)
    print(f"tau {tau}: mean {e.mean():.2f} m, median {np.median(e):.2f} m, share within 1 m {np.mean(e < 1):.2f}")
