"""Constant velocity's position error at tau on moving cars (val split), split into what the speed
and what the path gets wrong: moved along the true path by the constant-velocity distance (only the
speed wrong), and along the heading by the true distance (only the path wrong).

    python research/rounds/tracks_2026-12-25/speed_or_path.py
"""
import numpy as np
from world import val_scenes

scenes, _ = val_scenes()
for tau in (3, 5, 10):
    cv, spd, turn, dv = [], [], [], []
    for sc in scenes:
        b = sc["car_boxes"].astype(np.float64)
        T = b.shape[0]
        for t in range(12, T):
            then, prev, now = b[t - tau, :, :2], b[t - tau - 1, :, :2], b[t, :, :2]
            traj = b[t - tau:t + 1, :, :2]  # [tau+1, N, 2]
            seg = np.linalg.norm(np.diff(traj, axis=0), axis=-1)  # [tau, N]
            arc = np.concatenate([np.zeros((1, seg.shape[1])), np.cumsum(seg, 0)])
            v0 = np.linalg.norm(then - prev, axis=1)  # per frame
            moving = arc[-1] / tau >= 0.2  # >= 1 m/s
            pred = then + tau * (then - prev)
            cv.append(np.linalg.norm(pred - now, axis=1)[moving])
            # along the true path by the CV distance: only the speed is wrong
            want = np.minimum(v0 * tau, arc[-1] + 50)
            pts = []
            for n in range(b.shape[1]):
                a = arc[:, n]
                if want[n] >= a[-1]:
                    d = traj[-1, n] - traj[-2, n]; d = d / max(np.linalg.norm(d), 1e-9)
                    pts.append(traj[-1, n] + d * (want[n] - a[-1]))
                else:
                    pts.append(np.array([np.interp(want[n], a, traj[:, n, 0]), np.interp(want[n], a, traj[:, n, 1])]))
            pts = np.array(pts)
            spd.append(np.linalg.norm(pts - now, axis=1)[moving])
            # along the heading by the true distance: only the path is wrong
            h = (then - prev) / np.maximum(v0[:, None], 1e-9)
            turn.append(np.linalg.norm(then + h * arc[-1][:, None] - now, axis=1)[moving & (v0 > 0.05)])
            dv.append((arc[-1] / tau - v0)[moving] / 0.2)
    f = lambda x: np.concatenate(x)
    cv, spd, turn, dv = map(f, (cv, spd, turn, dv))
    print(f"tau {tau}: CV mean {cv.mean():.2f} m | speed wrong only {spd.mean():.2f} | path wrong only {turn.mean():.2f} | mean |dv| {np.abs(dv).mean():.2f} m/s  n={len(cv)}")
    print(f"   share CV err>1m {np.mean(cv>1):.2f}; speed-only>1m {np.mean(spd>1):.2f}; path-only>1m {np.mean(turn>1):.2f}")
