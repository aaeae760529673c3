"""Learning sanity: on a blob moving 1 cell per frame, a briefly trained ``ve`` beats ``none``."""

import pytest
import torch

from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.ve import VanillaEstimation

K, SIZE = 3, 12


def moving_blobs(n: int, generator: torch.Generator):
    """history [n,K,1,S,S] (frames t-tau-K+1 .. t-tau), tau [n] in {1, 2}, target [n,1,S,S] at t."""
    tau = torch.randint(1, 3, (n,), generator=generator)
    directions = torch.tensor([[1, 0], [-1, 0], [0, 1], [0, -1]], dtype=torch.float32)
    velocity = directions[torch.randint(0, 4, (n,), generator=generator)]  # cells per frame (x, y)
    now = 3.0 + torch.rand(n, 2, generator=generator) * (SIZE - 6.0)  # position at t, kept inside
    lags = torch.arange(K - 1, -1, -1, dtype=torch.float32)  # q = K-1 .. 0
    frame_lag = torch.cat([tau[:, None] + lags[None, :], torch.zeros(n, 1)], dim=1)  # [n, K+1]
    centres = now[:, None, :] - velocity[:, None, :] * frame_lag[..., None]  # [n, K+1, 2]
    grid = torch.arange(SIZE, dtype=torch.float32) + 0.5
    dx = grid[None, None, None, :] - centres[..., 0, None, None]  # columns are x (W axis)
    dy = grid[None, None, :, None] - centres[..., 1, None, None]  # rows are y (H axis)
    maps = torch.exp(-(dx**2 + dy**2) / 2.0).unsqueeze(2)  # [n, K+1, 1, S, S]
    return maps[:, :K], tau, maps[:, K]


def fit_and_score(model: torch.nn.Module, steps: int = 100, estimate_loss: bool = False) -> tuple[float, float]:
    """Train ``model`` on moving blobs (Adam, lr 1e-2, batches of 32), then (its MSE, none's MSE) on
    256 fresh blobs. ``estimate_loss``: also the auxiliary loss on the estimate before time modulation."""
    torch.manual_seed(0)
    generator = torch.Generator().manual_seed(0)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-2)
    for _ in range(steps):
        history, tau, target = moving_blobs(32, generator)
        out = model(history, tau, torch.zeros_like(target))
        loss = (out.feature - target).square().mean()
        if estimate_loss:
            loss = loss + (out.estimate - target).square().mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    history, tau, target = moving_blobs(256, torch.Generator().manual_seed(1))
    ego = torch.zeros_like(target)
    with torch.no_grad():
        mse = (model(history, tau, ego).feature - target).square().mean().item()
        mse_none = (NoCompensation(1, K)(history, tau, ego).feature - target).square().mean().item()
    return mse, mse_none


@pytest.mark.parametrize("residual, warp", [(True, False), (False, False), (True, True)])
def test_ve_learns_to_move_the_blob(residual, warp):
    torch.manual_seed(0)
    model = VanillaEstimation(
        channels=1, history=K, hidden=8, scales=2, residual=residual, frame_differences=residual, warp=warp
    )
    mse_ve, mse_none = fit_and_score(model)
    assert mse_ve < 0.5 * mse_none, (mse_ve, mse_none)
