"""research/probes/attention_swap.py: with --swap, FASE hands the fuser no attention (it recomputes it
from the estimated feature) and the feature estimate is unchanged; with --unmodulated, SyncNet hands
it the estimate from before time modulation."""

from __future__ import annotations

import torch
from helpers import benchmark_script

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.recurrent import RecurrentCompensator
from latcoop.components.compensators.syncnet import SyncNet


def test_drop_attention_keeps_the_feature_estimate(attention_net, make_inputs, monkeypatch):
    swap = benchmark_script("attention_swap")
    torch.manual_seed(0)
    fase = FeatureAttentionSymbioticEstimation(channels=8, history=3, hidden=6, scales=2)
    history, ego = make_inputs()
    tau = torch.tensor([0, 1, 2, 4])
    before = fase(history, tau, ego, attention_net(8))
    assert before.attention is not None
    monkeypatch.setattr(RecurrentCompensator, "forward", RecurrentCompensator.forward)  # undone after the test
    swap.drop_attention()
    after = fase(history, tau, ego, attention_net(8))
    assert after.attention is None and torch.equal(after.feature, before.feature)


def test_drop_modulation_hands_over_the_estimate_before_the_blend(attention_net, make_inputs, monkeypatch):
    torch.manual_seed(0)
    syncnet = SyncNet(channels=8, history=3, hidden=6, scales=2)
    with torch.no_grad():  # a change and a confidence away from their zero start, as after training
        for parameter in syncnet.parameters():
            parameter.add_(0.1 * torch.randn_like(parameter))
    history, ego = make_inputs()
    tau, attention = torch.tensor([0, 1, 2, 4]), attention_net(8)
    before = syncnet(history, tau, ego, attention)
    assert not torch.allclose(before.feature, before.estimate)
    monkeypatch.setattr(RecurrentCompensator, "forward", RecurrentCompensator.forward)  # undone after the test
    benchmark_script("attention_swap").drop_modulation()
    after = syncnet(history, tau, ego, attention)
    assert torch.equal(after.feature, before.estimate) and torch.equal(after.attention, before.attention)
