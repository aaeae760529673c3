"""``kalman``: late-collaboration compensation of neighbour detections by a constant-velocity Kalman filter.

For each link, the neighbour's boxes over its k received frames (already in the ego's current
frame) are associated into tracks, filtered on (x, y, vx, vy) and predicted tau frames past the
newest received frame, i.e. to the ego's present. Length, width and yaw are carried from the
last matched detection. Everything is batched over links and tracks; no trainable parameters.

Track slots: a detection d of frame q that matches no track starts the track in slot
``q * D + d``, so every link has ``k * D`` pre-allocated slots and no list grows.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from latcoop.components.compensators.inputs import check_latency
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.registry import register


def constant_velocity_model(dt: float | Tensor, process_noise: float, dtype: torch.dtype = torch.float64):
    """Transition F [4,4] and process noise Q [4,4] on state (x, y, vx, vy); ``dt`` [E] gives one
    of each per link ([E, 4, 4]).

    Q is the discrete white-noise-acceleration model with variance ``process_noise`` per axis:
    ``q * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]`` on (position, velocity) of each axis.
    """
    dt = torch.as_tensor(dt, dtype=dtype)
    transition = torch.eye(4, dtype=dtype).expand(*dt.shape, 4, 4).clone()
    transition[..., 0, 2] = transition[..., 1, 3] = dt
    noise = torch.zeros(*dt.shape, 4, 4, dtype=dtype)
    for pos, vel in ((0, 2), (1, 3)):
        noise[..., pos, pos] = dt**4 / 4
        noise[..., pos, vel] = noise[..., vel, pos] = dt**3 / 2
        noise[..., vel, vel] = dt**2
    return transition, noise * process_noise


def greedy_match(cost: Tensor) -> Tensor:
    """Greedy lowest-cost matching per link: ``cost`` [E, T, D] (inf = forbidden) -> track per detection [E, D] (-1 none).

    Greedy takes the cheapest remaining pair (ties: lowest track, then detection index) until none
    is left. Equivalently (the locally-dominant-pair form of greedy matching), every pair that is the
    cheapest of both its track's row and its detection's column is taken at once, those rows and
    columns are removed, and that repeats: the same matching in a few rounds instead of one per pair.
    """
    E, T, D = cost.shape
    match = torch.full((E, D), -1, dtype=torch.long, device=cost.device)
    if E == 0 or T == 0 or D == 0:
        return match
    detections = torch.arange(D, device=cost.device)
    links = torch.arange(E, device=cost.device)[:, None].expand(E, D)
    for _ in range(min(T, D)):  # every round takes at least the cheapest remaining pair of a link
        best_track = cost.argmin(dim=1)  # [E, D] cheapest track of each detection (first on ties)
        best_detection = cost.argmin(dim=2)  # [E, T] cheapest detection of each track (first on ties)
        value = torch.gather(cost, 1, best_track[:, None, :]).squeeze(1)  # [E, D]
        chosen = torch.isfinite(value) & (torch.gather(best_detection, 1, best_track) == detections)
        if not bool(chosen.any()):
            break
        match = torch.where(chosen, best_track, match)
        track_hit = torch.zeros(E, T, dtype=torch.bool, device=cost.device)
        track_hit[links[chosen], best_track[chosen]] = True
        cost = cost.masked_fill(track_hit[:, :, None] | chosen[:, None, :], float("inf"))
    return match


@register("compensator", "kalman")
class KalmanCompensator(nn.Module):
    """Track, filter and predict the neighbours' detections to the ego's present.

    Args:
        process_noise: white-noise acceleration variance q (m^2/s^4) of the constant-velocity model.
        measurement_noise: variance r (m^2) of a detected box centre.
        velocity_variance: initial variance (m^2/s^2) of a new track's velocity (which starts at 0).
        gate: largest centre distance (m) between a predicted track and a detection to associate them.
        max_coast: output tracks last detected at most this many frames before the newest received
            frame (0 = only tracks seen in the newest frame).
        min_speed: a static prior (m/s): tracks whose filtered speed is below it are predicted not to
            move. Over k = 3 frames of 0.2 s with r = 0.25 m^2 a parked car's velocity estimate has a
            standard deviation of about 1.8 m/s, so without the prior parked cars drift at prediction
            time. 0 disables it.
        heading: predict along the box's heading only (a car moves where it points): the filtered
            velocity is projected on the carried box's yaw axis, so the noise across the car, which
            at 1 s of prediction moves a box off its lane, is dropped.
        memory: in ``latcoop stream``, the received messages per link it keeps and filters over
            (its state across ego frames: the last ``memory`` captures that arrived, at their real
            intervals); 0 keeps the window's k. A window sample has no past, so there it reads k.
    """

    level = "detection"
    real_age = True  # takes real-valued latencies (fractional frames: sensor phases, real delays)

    def __init__(
        self,
        process_noise: float = 4.0,
        measurement_noise: float = 0.25,
        velocity_variance: float = 100.0,
        gate: float = 4.0,
        max_coast: int = 0,
        min_speed: float = 3.0,
        heading: bool = False,
        memory: int = 0,
    ) -> None:
        super().__init__()
        for key, value in (
            ("process_noise", process_noise),
            ("measurement_noise", measurement_noise),
            ("velocity_variance", velocity_variance),
            ("gate", gate),
        ):
            if not value > 0:
                raise ConfigError(f"compensator.{key}={value}: it must be a positive number.")
        if max_coast < 0:
            raise ConfigError(f"compensator.max_coast={max_coast}: it must be >= 0 frames.")
        if min_speed < 0:
            raise ConfigError(f"compensator.min_speed={min_speed}: it must be >= 0 m/s (0 disables the static prior).")
        if isinstance(memory, bool) or int(memory) != memory or memory < 0:
            raise ConfigError(f"compensator.memory={memory}: a whole number of messages per link, 0 for the window's k.")
        self.min_speed, self.heading, self.memory = float(min_speed), bool(heading), int(memory)
        self.process_noise, self.measurement_noise = float(process_noise), float(measurement_noise)
        self.velocity_variance, self.gate, self.max_coast = (
            float(velocity_variance),
            float(gate),
            int(max_coast),
        )

    def forward(self, boxes: Tensor, scores: Tensor, mask: Tensor, tau: Tensor, dt: float, gaps: Tensor | None = None):
        """boxes [E,k,D,5], scores [E,k,D], mask [E,k,D] bool, tau [E] frames, dt seconds per frame,
        ``gaps`` [E,k] frames between each received frame and the one before (None: 1, consecutive)
        -> (boxes [E,k*D,5], scores [E,k*D], mask [E,k*D]) predicted to the present."""
        self._check_tau(tau, boxes.shape[0])  # track() checks the rest
        newest, velocity, out_scores, out_mask = self.track(boxes, scores, mask, dt, gaps)
        # constant velocity from the newest received frame: x + v * tau * dt
        centre_now = newest[..., :2] + velocity * (tau.to(velocity.dtype) * dt).view(-1, 1, 1)
        out_boxes = torch.cat([centre_now, newest[..., 2:]], dim=-1).to(boxes.dtype)
        out_boxes = torch.where(out_mask[..., None], out_boxes, torch.zeros_like(out_boxes))
        return out_boxes, out_scores.to(boxes.dtype), out_mask

    def track(self, boxes: Tensor, scores: Tensor, mask: Tensor, dt: float, gaps: Tensor | None = None):
        """The tracks of the k received frames (arguments as ``forward``'s) at the newest of them:
        (boxes [E,k*D,5] with the filtered centre, velocity [E,k*D,2] m/s as predicted (the static
        prior and the heading applied), scores [E,k*D], mask [E,k*D]: the tracks to output), float64."""
        self._check(boxes, scores, mask, dt)
        E, k, D, _ = boxes.shape
        T = k * D
        device, f64 = boxes.device, torch.float64
        boxes, scores = boxes.to(f64), scores.to(f64)
        steps = torch.ones(E, k, dtype=f64, device=device) if gaps is None else gaps.to(device=device, dtype=f64).clamp_min(1)
        transitions, noises = (m.to(device) for m in constant_velocity_model(steps * dt, self.process_noise))  # [E, k, 4, 4]
        r = self.measurement_noise
        R = torch.eye(2, dtype=f64, device=device) * r
        new_cov = torch.diag(
            torch.tensor([r, r, self.velocity_variance, self.velocity_variance], dtype=f64, device=device)
        )

        state = boxes.new_zeros(E, T, 4)
        cov = boxes.new_zeros(E, T, 4, 4)
        carried = boxes.new_zeros(E, T, 4)  # length, width, yaw, score of the last matched detection
        alive = torch.zeros(E, T, dtype=torch.bool, device=device)
        last_seen = torch.zeros(E, T, dtype=torch.long, device=device)
        slots = torch.arange(T, device=device)

        for q in range(k):  # frames oldest -> newest (a fixed, small number of steps)
            centre, present = boxes[:, q, :, :2], mask[:, q]
            if q > 0:  # predict each link's tracks over its own interval to this frame
                transition, noise = transitions[:, q, None], noises[:, q, None]  # [E, 1, 4, 4]
                state = (transition @ state.unsqueeze(-1)).squeeze(-1)
                cov = transition @ cov @ transition.transpose(-1, -2) + noise
                distance = torch.cdist(state[..., :2], centre)  # [E, T, D]
                allowed = alive[:, :, None] & present[:, None, :] & (distance <= self.gate)
                match = greedy_match(distance.masked_fill(~allowed, float("inf")))
            else:
                match = torch.full((E, D), -1, dtype=torch.long, device=device)
            matched = match >= 0
            # Scatter each matched detection to its track: measurement z and attributes per slot.
            hit = matched[:, None, :] & (match[:, None, :] == slots[None, :, None])  # [E, T, D]
            updated = hit.any(dim=2)
            z = torch.einsum("etd,edc->etc", hit.to(f64), centre)
            state, cov = self._update(state, cov, z, R, updated)
            # Unmatched detections open new tracks in their own slot q*D + d.
            spawn = boxes.new_zeros(E, T, dtype=torch.bool)
            spawn[:, q * D : (q + 1) * D] = present & ~matched
            spawn_state = torch.zeros_like(state)
            spawn_state[:, q * D : (q + 1) * D, :2] = centre
            state = torch.where(spawn[..., None], spawn_state, state)
            cov = torch.where(spawn[..., None, None], new_cov, cov)
            attrs = torch.cat([boxes[:, q, :, 2:], scores[:, q, :, None]], dim=-1)  # [E, D, 4]
            carried = torch.where(
                updated[..., None], torch.einsum("etd,edc->etc", hit.to(f64), attrs), carried
            )
            carried[:, q * D : (q + 1) * D] = torch.where(
                spawn[:, q * D : (q + 1) * D, None], attrs, carried[:, q * D : (q + 1) * D]
            )
            seen = updated | spawn
            alive = alive | seen
            last_seen = torch.where(seen, torch.full_like(last_seen, q), last_seen)

        # the static prior keeps slow tracks (parked cars, within velocity noise) where they are
        velocity = state[..., 2:]
        velocity = torch.where(velocity.norm(dim=-1, keepdim=True) < self.min_speed, torch.zeros_like(velocity), velocity)
        if self.heading:  # along the car's axis (either way: a box's yaw is defined up to pi)
            axis = torch.stack([torch.cos(carried[..., 2]), torch.sin(carried[..., 2])], dim=-1)
            velocity = (velocity * axis).sum(-1, keepdim=True) * axis
        out_mask = alive & (k - 1 - last_seen <= self.max_coast)
        out_scores = torch.where(out_mask, carried[..., 3], torch.zeros_like(carried[..., 3]))
        return torch.cat([state[..., :2], carried[..., :3]], dim=-1), velocity, out_scores, out_mask

    @staticmethod
    def _update(state: Tensor, cov: Tensor, z: Tensor, R: Tensor, updated: Tensor) -> tuple[Tensor, Tensor]:
        """Kalman update with H = [I2 0] (Joseph form), applied where ``updated``."""
        innovation_cov = cov[..., :2, :2] + R
        gain = cov[..., :, :2] @ torch.linalg.inv(innovation_cov)  # [E, T, 4, 2]
        new_state = state + (gain @ (z - state[..., :2]).unsqueeze(-1)).squeeze(-1)
        kh = torch.zeros_like(cov)
        kh[..., :, :2] = gain
        joseph = torch.eye(4, dtype=cov.dtype, device=cov.device) - kh
        new_cov = joseph @ cov @ joseph.transpose(-1, -2) + gain @ R @ gain.transpose(-1, -2)
        return (
            torch.where(updated[..., None], new_state, state),
            torch.where(updated[..., None, None], new_cov, cov),
        )

    @staticmethod
    def _check(boxes: Tensor, scores: Tensor, mask: Tensor, dt: float) -> None:
        if boxes.dim() != 4 or boxes.shape[-1] != 5:
            raise DataError(
                "compensator 'kalman': boxes must be [E, k, D, 5] (links, received frames, detections, "
                f"(x, y, length, width, yaw)), got shape {tuple(boxes.shape)}."
            )
        E, k, D, _ = boxes.shape
        for label, tensor in (("scores", scores), ("mask", mask)):
            if tuple(tensor.shape) != (E, k, D):
                raise DataError(
                    f"compensator 'kalman': {label} must be [E, k, D] = {(E, k, D)} to match boxes "
                    f"{tuple(boxes.shape)}, got {tuple(tensor.shape)}."
                )
        if mask.dtype != torch.bool:
            raise DataError(f"compensator 'kalman': mask must be a bool tensor, got dtype {mask.dtype}.")
        if not dt > 0:
            raise DataError(
                f"compensator 'kalman': dt={dt} must be the positive frame period in seconds (0.2 at 5 Hz)."
            )

    @staticmethod
    def _check_tau(tau: Tensor, E: int) -> None:
        if tuple(tau.shape) != (E,):
            raise DataError(f"compensator 'kalman': tau must hold one latency per link, shape {(E,)}, got {tuple(tau.shape)}.")
        check_latency("kalman", tau, real=True)
