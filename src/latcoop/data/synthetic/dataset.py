"""Collaborative samples (scene, t, ego) over cached synthetic scenes.

Every connected vehicle is an ego in turn (the RSU is a neighbour only: the benchmark detects
for vehicles, as V2X-Sim's). The J = agents - 1 neighbour slots hold the other agents in agent
order. A sample at time t needs frames back to t - reach - (k - 1), where ``reach`` is the
largest latency the dataset supports; earlier t are excluded, never padded.

The channel draw of sample ``i`` uses ``channel.generator(split, i, epoch)``. The training loader's
sampler (``latcoop.data.resumable.EpochSampler``) yields ``(epoch, i)`` keys so that a new epoch gives new latencies while
staying reproducible; plain integer keys mean epoch 0 (val/test: identical in every run).

Pose error is applied here and only here: ``history_pose`` is computed from the poses the agents
*report* (``pose_error.reported``, drawn per scene and epoch), so every consumer of a message's
pose (the feature warp, early fusion, late fusion's box transform and the Kalman filter) sees the
same erroneous pose, as a real ego would. Ground truth, ``current_pose`` (supervision) and the
motion mask keep the true poses.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch
from torch.utils.data import Dataset

from latcoop.core.errors import ConfigError, DataError
from latcoop.data.groundtruth import check_rule, compact, ground_truth
from latcoop.data.motion import forward_motion, motion_flow, motion_mask
from latcoop.data.resumable import sample_key
from latcoop.data.world.boxes import relative_pose
from latcoop.data.world.config import WorldConfig
from latcoop.data.world.extrapolate import extrapolate_boxes
from latcoop.data.world.scene import moved_grid
from latcoop.data.world.timing import FRAME_US, capture_us, cars_at_capture, check_capture_us
from latcoop.data.world.voxels import unpack
from latcoop.latency.channel.base import Channel, Links
from latcoop.latency.pose_error.base import PoseError
from latcoop.latency.pose_error.none import NoPoseError

# What the compensator's feature target shows (data.supervision): ``current``, each neighbour's
# true grid at t from its pose at t; ``motion``, its newest received grid re-rendered with the
# traffic of t (same pose and sensor noise), so that it differs from the stale one only where cars moved;
# ``extrapolated``, the same against the traffic each car's motion in the k received frames predicts
# for t (data/world/extrapolate.py): a bound on what any compensator can know, for ``model.oracle``.
SUPERVISION = ("current", "motion", "extrapolated")
# With sensor phases a message's age reaches past its delay by up to two frames (the sender's phase
# below one, the two jitters below half a frame each): a phased split's first sample is that much later.
PHASE_FRAMES = 2


class SyntheticCollabDataset(Dataset):
    """Samples of one split; each item is a dict of tensors that ``collate`` turns into a CollabBatch."""

    def __init__(
        self,
        scenes: list[dict[str, np.ndarray]],
        world: WorldConfig,
        split: str,
        history: int,
        reach: int,
        channel: Channel,
        gt_rule: str = "visible",
        supervision: str = "current",
        pose_error: Optional[PoseError] = None,
        motion_flow: bool = False,
        forward_motion: bool = False,
    ) -> None:
        self.pose_error = pose_error if pose_error is not None else NoPoseError()
        self.with_motion_flow = bool(motion_flow)  # only flow supervision and the flow oracle read it
        self.with_forward_motion = bool(forward_motion)  # only motion supervision (model.motion_weight) reads it
        if supervision not in SUPERVISION:
            raise ConfigError(f"data.supervision={supervision!r}: use one of {', '.join(SUPERVISION)}.")
        self.supervision = supervision
        if history < 1:
            raise ConfigError(f"data.history={history}: at least one received frame (k >= 1) is needed.")
        self.scenes, self.world, self.split, self.history = scenes, world, split, int(history)
        self.reach = max(int(reach), int(np.ceil(channel.max_tau)))
        self.channel, self.gt_rule = channel, check_rule(gt_rule)
        for s, scene in enumerate(scenes):
            if "capture_us" in scene:
                check_capture_us(scene["capture_us"], f"{split} scene {s}")
        phased = any("capture_us" in scene for scene in scenes)
        self.first = first = self.reach + self.history - 1 + PHASE_FRAMES * phased
        rows = []
        for s, scene in enumerate(scenes):  # index building, not a forward pass
            egos = np.flatnonzero(scene["agent_car"] >= 0)
            t = np.arange(first, scene["bev"].shape[1])
            grid_s, grid_t, grid_e = np.meshgrid([s], t, egos, indexing="ij")
            rows.append(np.stack([grid_s.ravel(), grid_t.ravel(), grid_e.ravel()], 1))
        self.index = np.concatenate(rows) if rows else np.zeros((0, 3), dtype=np.int64)
        # Every agent-frame of the split has one integer key (scene offset + agent * frames + t):
        # it names a received grid, so a frozen encoder's features can be cached by it.
        sizes = [scene["bev"].shape[0] * scene["bev"].shape[1] for scene in scenes]
        self.frame_offset = np.cumsum([0, *sizes])[:-1]
        if scenes and len(self.index) == 0:
            raise ConfigError(
                f"The {split} split has no samples: scenes of data.frames={world.frames} frames are too short "
                f"for latencies up to {self.reach} with history k={self.history} (t must be >= {first}). "
                "Raise data.frames or lower data.max_tau / the channel's maximum latency."
            )

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, key) -> dict:
        epoch, i = sample_key(key)
        s, t, ego = (int(v) for v in self.index[i])
        neighbours = np.delete(np.arange(self.scenes[s]["bev"].shape[0]), ego)
        links = Links(self.split, epoch, s, t, ego, neighbours)
        delay, delivered = self.channel.sample(self.channel.generator(self.split, i, epoch), len(neighbours), links)
        if delay.max(initial=0) > self.reach:
            raise DataError(
                f"The channel drew tau={float(delay.max()):g} but the {self.split} samples only support latencies up "
                f"to {self.reach} frames (data.max_tau). Raise data.max_tau to at least {int(np.ceil(delay.max()))}."
            )
        return self.sample(i, epoch, self.received_frames(s, t, ego, neighbours, delay), delivered)

    def received_frames(self, s: int, t: int, ego: int, neighbours: np.ndarray, delay: np.ndarray) -> np.ndarray:
        """[J, k] the frames (oldest first) of each link's k newest captures that have arrived by the
        ego's capture of frame t, each message ``delay`` [J] frames (whole or real) after its capture.
        Synchronised sensors and whole frames give t - tau - (k - 1) .. t - tau."""
        capture = capture_us(self.scenes[s])
        deadline = capture[ego, t] - np.rint(np.asarray(delay, dtype=np.float64) * FRAME_US).astype(np.int64)
        newest = np.array([np.searchsorted(capture[n], d, side="right") - 1 for n, d in zip(neighbours, deadline, strict=True)])
        return newest[:, None] - np.arange(self.history - 1, -1, -1)[None, :]

    def sample(self, i: int, epoch: int, frames: np.ndarray, delivered: np.ndarray) -> dict:
        """Sample ``i``'s ego frame with the neighbours' messages captured at ``frames`` [J, k]
        (oldest first; the newest sets each link's tau) and ``delivered`` [J]: the window's k
        consecutive captures (``__getitem__``), or what a stream had received (``latcoop.run.stream``)."""
        s, t, ego = (int(v) for v in self.index[i])
        scene, grid, k = self.scenes[s], self.world.grid, frames.shape[1]
        neighbours = np.delete(np.arange(scene["bev"].shape[0]), ego)
        capture = capture_us(scene)
        age_us = capture[ego, t] - capture[neighbours[:, None], frames]  # [J, k] capture to the ego's present
        early = (age_us < 0) & delivered[:, None]
        if early.any():
            j = int(np.argwhere(early)[0, 0])
            raise DataError(
                f"{self.split} scene {s}: agent {int(neighbours[j])}'s capture of frame {int(frames[j, -1])} is after ego "
                f"{ego}'s present (frame {t}, {capture[ego, t] / 1e6:.6f} s): a message cannot be received before it is "
                "captured; check the capture times or the frames handed to sample()."
            )
        tau = np.rint(age_us[:, -1] / FRAME_US).astype(np.int64)  # whole frames, for what counts latency in frames
        ego_pose = scene["agent_pose"][ego, t].astype(np.float64)
        history_bev = unpack(scene["bev"][neighbours[:, None], frames], grid)
        history_bev[~delivered] = 0  # a dropped message carries nothing
        # what the message says: the neighbour's reported pose at capture, seen from where the ego
        # believes it is now (its true pose unless pose_error.ego)
        reported = self.pose_error.reported(scene["agent_pose"], self.split, s, epoch)
        believed = reported[ego, t] if self.pose_error.ego else ego_pose
        history_pose = relative_pose(reported[neighbours[:, None], frames], believed)
        history_pose[~delivered] = 0.0
        gt, gt_mask = compact(*ground_truth(scene, np.array([ego]), np.array([t]), grid.range, self.gt_rule))
        first_key, num_frames = int(self.frame_offset[s]), scene["bev"].shape[1]
        current_bev = unpack(scene["bev"][neighbours, t], grid)
        current_pose = relative_pose(scene["agent_pose"][neighbours, t].astype(np.float64), ego_pose)
        current_key = first_key + neighbours * num_frames + t
        if self.supervision != "current":
            # the newest received frame re-rendered with the traffic of t (or with the traffic its
            # history predicts for t): it differs from the stale message only where cars moved
            late = np.flatnonzero(delivered & (tau > 0))
            for j in late:  # data loading, not a forward pass: one sweep per late link
                if self.supervision == "motion":
                    cars = cars_at_capture(scene, ego, t)
                else:
                    cars = extrapolate_boxes(cars_at_capture(scene, neighbours[j], frames[j]), int(tau[j]))
                current_bev[j] = moved_grid(scene, self.world, int(neighbours[j]), int(frames[j, -1]), cars)
            # supervision: the true pose of the newest received frame
            newest = scene["agent_pose"][neighbours[late], frames[late, -1]].astype(np.float64)
            current_pose[late] = relative_pose(newest, ego_pose)
            current_key[late] = -1  # not a stored grid: never cached
        hist_gt, hist_mask = ground_truth(scene, np.repeat(neighbours, k), frames.ravel(), grid.range, self.gt_rule)
        hist_gt, hist_mask = compact(hist_gt.reshape(len(neighbours), k, -1, 5), hist_mask.reshape(len(neighbours), k, -1))
        hist_mask &= delivered[:, None, None]
        hist_gt[~delivered] = 0.0
        # the traffic each link's newest capture saw (a dropped link: none, so nothing moved) and now
        now = cars_at_capture(scene, ego, t)
        then = np.where(delivered[:, None, None], cars_at_capture(scene, neighbours, frames[:, -1]), now[None])
        return {
            "ego_bev": _grid(unpack(scene["bev"][ego, t], grid)),
            "history_bev": _grid(history_bev),
            "history_pose": torch.from_numpy(history_pose.astype(np.float32)),
            "tau": torch.from_numpy(np.where(delivered, tau, 0)),
            "neighbour_mask": torch.from_numpy(delivered),
            "current_bev": _grid(current_bev),
            "current_pose": torch.from_numpy(current_pose.astype(np.float32)),
            "history_key": torch.from_numpy(first_key + neighbours[:, None] * num_frames + frames),
            "history_age": torch.from_numpy((age_us / 1e6).astype(np.float32)),
            "current_key": torch.from_numpy(current_key),
            "gt_boxes": torch.from_numpy(gt[0]),
            "gt_mask": torch.from_numpy(gt_mask[0]),
            "history_gt_boxes": torch.from_numpy(hist_gt),
            "history_gt_mask": torch.from_numpy(hist_mask),
            "motion_mask": torch.from_numpy(
                motion_mask(then, now, ego_pose, grid)
            ),
            "motion_flow": torch.from_numpy(
                motion_flow(then, now, ego_pose, grid)
            ) if self.with_motion_flow else None,
            "forward_motion": torch.from_numpy(
                forward_motion(then, now, ego_pose, grid,
                               seen=scene["counts"][neighbours, frames[:, -1]] >= 1)
            ) if self.with_forward_motion else None,
            "meta": {"scene": s, "t": t, "ego": ego, "neighbours": neighbours, "index": i, "split": self.split},
        }


def _grid(occupancy: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(occupancy).to(torch.float32)
