"""Local correlation of two feature maps: the motion evidence a flow estimator reads directly.

A moved car is a pattern that reappears displaced. Frame differences show *that* something
changed; a cost volume (FlowNet's correlation layer) shows *where it went*: channel ``d`` at cell p
is the cosine similarity of ``a(p)`` and ``b(p - d)`` for every displacement d within ``radius``
cells, so a car that moved by v cells peaks at ``d = v``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor


def displacements(radius: int) -> list[tuple[int, int]]:
    """The (dx, dy) displacements of the cost volume's channels, row-major, dy outer."""
    return [(dx, dy) for dy in range(-radius, radius + 1) for dx in range(-radius, radius + 1)]


def local_correlation(a: Tensor, b: Tensor, radius: int) -> Tensor:
    """Cost volume [n, (2r+1)^2, h, w]: cosine of ``a(p)`` and ``b(p - d)`` per displacement d.

    ``a``, ``b`` [n, c, h, w]. Cells that ``p - d`` takes outside the map score 0. The loop runs
    over the (2r+1)^2 displacements, never over links: each is one product over the whole batch.
    """
    h, w = a.shape[-2:]
    a = F.normalize(a, dim=1, eps=1e-6)
    padded = F.pad(F.normalize(b, dim=1, eps=1e-6), (radius, radius, radius, radius))
    scores = [
        (a * padded[:, :, radius - dy : radius - dy + h, radius - dx : radius - dx + w]).sum(1)
        for dx, dy in displacements(radius)
    ]
    return torch.stack(scores, dim=1)
