"""benchmarks/attention_swap.py: with --swap, FASE hands the fuser no attention (it recomputes it
from the estimated feature) and the feature estimate is unchanged."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import torch

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.recurrent import RecurrentCompensator

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "attention_swap.py"


def test_drop_attention_keeps_the_feature_estimate(attention_net, make_inputs, monkeypatch):
    spec = importlib.util.spec_from_file_location("attention_swap", SCRIPT)
    swap = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(swap)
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
