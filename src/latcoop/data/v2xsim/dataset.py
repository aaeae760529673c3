"""V2X-Sim samples through the shared ``SyntheticCollabDataset`` (channel, history, poses, collation).

The shared dataset builds every sample; this subclass adds what real data needs:

- a sample exists only where the ego has a file at t (the release skips keyframes);
- a neighbour slot is masked (``neighbour_mask`` False, zeros everywhere) when the agent is not in
  the scene (placeholder files) or lacks any of its k received keyframes or its keyframe at t;
- ground truth is each agent's own box list (V2X-Sim has no box identities across agents): the
  ego's cars at t whose centre lies within the grid square plus ``RELEASE_MARGIN`` (the release
  keeps ``max(|x|, |y|) <= 32.5`` m, coperception ``obj_util.generate_object_detection_gt``), and
  each neighbour's cars at its received keyframes by the same rule.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch

from latcoop.core.errors import ConfigError
from latcoop.data.groundtruth import compact
from latcoop.data.synthetic.dataset import SyntheticCollabDataset
from latcoop.data.world.config import GridConfig, WorldConfig
from latcoop.latency.channel.base import Channel
from latcoop.latency.pose_error.base import PoseError

# The release keeps a box whose centre is at most half a metre outside the grid square.
RELEASE_MARGIN = 0.5


class V2XSimCollabDataset(SyntheticCollabDataset):
    """Samples (scene, t, ego) of converted V2X-Sim scenes (``convert.convert_scene``)."""

    def __init__(
        self,
        scenes: list[dict[str, np.ndarray]],
        grid: GridConfig,
        split: str,
        history: int,
        reach: int,
        channel: Channel,
        pose_error: Optional[PoseError] = None,
    ) -> None:
        frames = max([s["bev"].shape[1] for s in scenes] + [2])
        # The shared dataset reads only ``world.grid`` (and ``frames`` for its messages); it applies
        # the pose error to the reported poses (the scene's world frame is the RSU's LiDAR frame).
        super().__init__(
            scenes, WorldConfig(frames=frames, grid=grid), split, history, reach, channel, gt_rule="all", pose_error=pose_error
        )
        if len(self.index):
            s, t, ego = self.index.T
            ego_present = np.array([scenes[si]["present"][e, ti] for si, ti, e in zip(s, t, ego, strict=True)], dtype=bool)
            self.index = self.index[ego_present]
        if scenes and len(self.index) == 0:
            raise ConfigError(
                f"The {split} split of V2X-Sim has no samples: no vehicle has a keyframe at t >= {self.reach + self.history - 1} "
                f"(latencies up to {self.reach}, history k={self.history}). Lower data.max_tau / data.history or add scenes."
            )

    def __getitem__(self, key) -> dict:
        item = super().__getitem__(key)
        meta = item["meta"]
        scene, t, ego, neighbours = self.scenes[meta["scene"]], meta["t"], meta["ego"], meta["neighbours"]
        k = self.history
        tau = item["tau"].numpy()
        frames = t - tau[:, None] - np.arange(k - 1, -1, -1)[None, :]  # [J, k]; only used where delivered
        present = scene["present"]
        usable = item["neighbour_mask"].numpy() & present[neighbours[:, None], frames].all(axis=1) & present[neighbours, t]
        gone = torch.from_numpy(~usable)
        for name in ("history_bev", "history_pose", "current_bev", "current_pose", "tau"):
            item[name][gone] = 0
        item["neighbour_mask"] = torch.from_numpy(usable)
        item["motion_mask"] = item["motion_flow"] = item["forward_motion"] = None  # V2X-Sim boxes carry no identity across frames: motion is unknown

        limit = self.world.grid.range + RELEASE_MARGIN
        gt, gt_mask = compact(*_in_square(scene["agent_boxes"][ego, t][None], scene["agent_box_mask"][ego, t][None], limit))
        hist_boxes = scene["agent_boxes"][neighbours[:, None], frames]  # [J, k, M, 5], each in its own frame
        hist_mask = scene["agent_box_mask"][neighbours[:, None], frames] & usable[:, None, None]
        hist_boxes, hist_mask = compact(*_in_square(hist_boxes, hist_mask, limit))
        item["gt_boxes"], item["gt_mask"] = torch.from_numpy(gt[0]), torch.from_numpy(gt_mask[0])
        item["history_gt_boxes"], item["history_gt_mask"] = torch.from_numpy(hist_boxes), torch.from_numpy(hist_mask)
        meta["scene_id"] = int(scene["scene_id"])
        return item


def _in_square(boxes: np.ndarray, mask: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """Keep boxes whose centre lies in the square of half-side ``limit``."""
    inside = mask & (np.abs(boxes[..., 0]) <= limit) & (np.abs(boxes[..., 1]) <= limit)
    return np.where(inside[..., None], boxes, 0.0).astype(np.float32), inside
