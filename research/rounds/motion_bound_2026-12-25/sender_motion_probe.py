"""Is the estimate worse where the sender moves? |estimate| / |truth| and the error on moving-car
cells, split by whether the sender moved over its k received frames (a moving sender's older frames
are resampled differently from its newest when warped to the ego's present; a parked one's are not).

    python research/rounds/motion_bound_2026-12-25/sender_motion_probe.py <bev_flow checkpoint> <tau>
"""

import torch
from probe_setup import frozen_model

from latcoop.geometry.warp import target_flow

model, batches, tau = frozen_model()
rows = {True: [], False: []}
with torch.no_grad():
    for b in batches:
        m = b.neighbour_mask
        d = model(b)["estimate"].displacement
        truth, cover = target_flow(b.forward_motion[m], (32, 32), 32.0)
        pose = b.history_pose[m]  # [E, k, 3]
        moving_sender = (pose[:, -1, :2] - pose[:, 0, :2]).norm(dim=-1) > 1.0
        sel = (cover[:, 0] >= 0.5) & (truth.norm(dim=1) > 0.5)
        for flag in (True, False):
            s = sel & moving_sender.view(-1, 1, 1).eq(flag)
            p, t = d.permute(0, 2, 3, 1)[s], truth.permute(0, 2, 3, 1)[s]
            rows[flag].append(torch.stack([p.norm(dim=1) / t.norm(dim=1), (p - t).norm(dim=1) * 2, t.norm(dim=1) * 2], 1))
for flag, parts in rows.items():
    x = torch.cat(parts)
    print(f"sender {'moving' if flag else 'parked'}: cells {len(x)}  |truth| {x[:, 2].mean():.2f} m  ratio median {x[:, 0].median():.2f}  error mean {x[:, 1].mean():.2f} m")
