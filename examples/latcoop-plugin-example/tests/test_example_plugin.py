"""The plugin's own tests: its contract with latcoop, without training anything."""

import torch
from latcoop_plugin_example.gated import GatedMeanFuser
from latcoop_plugin_example.linear import LinearExtrapolation


def test_linear_is_exact_at_zero_latency_and_extrapolates_a_ramp():
    comp = LinearExtrapolation(channels=2, gain=1.0)
    # A feature that grows by 1 per frame: linear extrapolation recovers it exactly.
    history = torch.stack([torch.full((3, 2, 4, 4), float(q)) for q in range(3)], dim=1)
    tau = torch.tensor([0, 1, 4])
    out = comp(history, tau, ego=torch.zeros(3, 2, 4, 4)).feature
    for link, steps in enumerate(tau.tolist()):
        torch.testing.assert_close(out[link], torch.full((2, 4, 4), 2.0 + steps))


def test_gated_fuser_ignores_absent_neighbours():
    fuser = GatedMeanFuser(channels=3)
    ego, neighbours = torch.randn(2, 3, 4, 4), torch.randn(2, 2, 3, 4, 4)
    mask = torch.tensor([[True, False], [True, False]])
    before = fuser(ego, neighbours, mask)
    neighbours[:, 1] = 1e3
    torch.testing.assert_close(fuser(ego, neighbours, mask), before)


def test_both_keep_latcoop_s_contract():
    """Every attribute latcoop reads is declared (latcoop.core.contracts; a missing one raises ConfigError)."""
    from latcoop.core import contracts
    contracts.check("compensator", LinearExtrapolation(channels=2))
    contracts.check("fuser", GatedMeanFuser(channels=3))
