"""How well a sender's own detections, tracked over H of its frames, predict where a car is tau
frames later: the senders' detections (the frozen DiscoNet's encoder and head alone, as box_flow's
senders run them) matched to the world's cars, then constant velocity from the last two, and
constant acceleration (a quadratic least-squares fit of the centres over the last H frames), each
predicted tau frames on, against the world's truth. And the same predictors on the true centres.
N val batches, moving cars (>= 1 m/s).

    python research/rounds/tracks_2026-12-25/track_noise.py <DiscoNet checkpoint> <tau> [H]
"""

import sys

import numpy as np
import torch

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[1] / "motion_bound_2026-12-25"))
H = int(sys.argv.pop(3)) if len(sys.argv) > 3 else 8
from probe_setup import frozen_model  # noqa: E402

from latcoop.data.world.boxes import to_frame  # noqa: E402

model, batches, tau = frozen_model(["method=disconet_box_flow", "data=default", "data.batch_size=8", f"data.history={H}"])
from world import val_scenes  # noqa: E402

scenes, _ = val_scenes()


def fit(times, xy, at, degree):
    """Polynomial least squares per axis, evaluated at ``at``."""
    coef = np.polyfit(times, xy, degree)
    return np.array([np.polyval(coef[:, a], at) for a in range(2)])


rows = {"det err (m)": [], "cv true": [], "ca true": [], "cv det": [], "ca det": [], "ca det k=3": []}
for b in batches:
    m = b.neighbour_mask
    poses = b.history_pose[m].flatten(0, 1)
    with torch.no_grad():
        det = model.pipeline.sender_boxes(b.history_bev[m], poses)  # ego frame at t
    e = 0
    for i in range(len(b.meta["t"])):
        scene, t, ego = scenes[int(b.meta["scene"][i])], int(b.meta["t"][i]), int(b.meta["ego"][i])
        pose = scene["agent_pose"][ego, t].astype(np.float64)
        for j, sender in enumerate(b.meta["neighbours"][i].tolist()):
            if not m[i, j]:
                continue
            tj = int(b.tau[i, j]); frames = np.arange(t - tj - H + 1, t - tj + 1)
            cars = np.stack([to_frame(scene["car_boxes"][f].astype(np.float64), pose) for f in [*frames, t]])  # [H+1, N, 5]
            seen = (scene["counts"][sender, frames] >= 5).all(0) & (scene["agent_car"][sender] != np.arange(cars.shape[1]))
            moving = np.linalg.norm(cars[-1, :, :2] - cars[-2, :, :2], axis=1) / (tj * 0.2) >= 1
            bx = det.boxes[e].numpy(); ok = (det.mask[e] & (det.scores[e] >= 0.3)).numpy(); e += 1
            for n in np.flatnonzero(seen & moving):
                track = []
                for q in range(H):
                    d = np.linalg.norm(bx[q, :, :2] - cars[q, n, :2], axis=1); d[~ok[q]] = np.inf
                    track.append(bx[q, d.argmin(), :2] if d.min() < 1.5 else None)
                if any(p is None for p in track):
                    continue
                track, true = np.array(track), cars[:H, n, :2]
                rows["det err (m)"].append(np.linalg.norm(track - true, axis=1).mean())
                times, now = np.arange(H, dtype=float), H - 1 + tj
                for name, xy in (("true", true), ("det", track)):
                    cv = xy[-1] + tj * (xy[-1] - xy[-2])
                    rows[f"cv {name}"].append(np.linalg.norm(cv - cars[-1, n, :2]))
                    rows[f"ca {name}"].append(np.linalg.norm(fit(times, xy, now, 2) - cars[-1, n, :2]))
                rows["ca det k=3"].append(np.linalg.norm(fit(times[-3:], track[-3:], now, 2) - cars[-1, n, :2]))
print(f"tau {tau}, H {H}, tracks {len(rows['cv true'])}")
for k, v in rows.items():
    v = np.array(v)
    print(f"  {k:12s} mean {v.mean():.2f}  median {np.median(v):.2f}  < 1 m {np.mean(v < 1):.2f}")
