"""Position error on moving cars (>= 1 m/s, val split) of the world's extrapolation from perfect
tracks: k = 2 (constant velocity) and k = 3 (constant turn rate and acceleration), at tau frames.

    python research/rounds/tracks_2026-12-25/position_errors.py
"""
import numpy as np
from latcoop.data.world.extrapolate import extrapolate_boxes
from world import val_scenes

scenes, _ = val_scenes()
for tau in (1, 3, 5, 10):
  for k in (2, 3):
    e = []
    for sc in scenes:
        b = sc["car_boxes"].astype(np.float64)
        for t in range(12, b.shape[0]):
            hist = b[t - tau - k + 1:t - tau + 1]
            moving = np.linalg.norm(b[t, :, :2] - b[t - tau, :, :2], axis=1) / (tau * 0.2) >= 1
            p = extrapolate_boxes(hist, tau)
            e.append(np.linalg.norm(p[:, :2] - b[t, :, :2], axis=1)[moving])
    e = np.concatenate(e)
    print(f"tau {tau} k {k}: mean {e.mean():.2f} median {np.median(e):.2f} <1m {np.mean(e<1):.2f}")
