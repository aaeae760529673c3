"""Every feature-level compensator beside every intermediate fuser: the estimate fuses and trains."""

from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf
from torch import nn

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.syncnet import SyncNet
from latcoop.components.compensators.ve import VanillaEstimation
from latcoop.core import registry

C, K = 8, 3
FUSER_CONF = Path(__file__).resolve().parents[2] / "conf" / "fuser"
FUSERS = ["disconet", "v2vnet", "attention", "max", "mean", "sum", "cat"]
COMPENSATORS = {
    "none": NoCompensation,
    "ve": VanillaEstimation,
    "fase": FeatureAttentionSymbioticEstimation,
    "syncnet": SyncNet,
}


def build_fuser(name: str) -> nn.Module:
    """The fuser from its shipped YAML, through the registry as the CLI builds it."""
    cfg = OmegaConf.create({"encoder": {"channels": C}, "fuser": OmegaConf.load(FUSER_CONF / f"{name}.yaml")})
    args = OmegaConf.to_container(cfg.fuser, resolve=True)
    if name == "disconet":
        args["hidden"] = [8, 4]
    return registry.build("fuser", args)


@pytest.mark.parametrize("fuser_name", FUSERS)
@pytest.mark.parametrize("name", sorted(COMPENSATORS))
def test_compensate_then_fuse(name, fuser_name, make_inputs):
    fuser = build_fuser(fuser_name)
    torch.manual_seed(0)
    args = {"channels": C, "history": K} | ({} if name == "none" else {"hidden": 6, "scales": 2})
    compensator = COMPENSATORS[name](**args)
    # 2 egos x 3 neighbour slots, 4 present links
    mask = torch.tensor([[True, True, False], [True, False, True]])
    history, link_ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    history.requires_grad_()  # the encoder's output: gradients must flow back through the compensator
    ego = link_ego[[0, 2]]
    link_ego = ego[mask.nonzero()[:, 0]]
    attention_fn = fuser.attention if fuser.has_attention else None
    estimate = compensator(history, torch.tensor([0, 1, 3, 5]), link_ego, attention_fn)
    assert (estimate.attention is not None) == (name in ("fase", "syncnet") and attention_fn is not None)
    neighbours = ego.new_zeros(2, 3, C, 8, 8).index_put((mask,), estimate.feature)
    attention = None
    if estimate.attention is not None:
        attention = ego.new_zeros(2, 3, 1, 8, 8).index_put((mask,), estimate.attention)
    fused = fuser(ego, neighbours, mask, attention)
    assert fused.shape == (2, C, 8, 8)
    fused.square().mean().backward()
    assert history.grad is not None and history.grad.abs().sum() > 0
    trainable = list(compensator.parameters())
    if trainable:
        assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in trainable)
