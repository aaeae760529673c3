"""The feature-stage fuser contract, checked for every feature fuser built from its YAML."""

from __future__ import annotations

import pytest
import torch

from latcoop.core.errors import ConfigError

# (every fuser YAML against its constructor's arguments: foundation/test_component_contract.py)
FEATURE_FUSERS = ["single", "disconet", "v2vnet", "attention", "max", "mean", "sum", "cat"]
pytestmark = pytest.mark.parametrize("name", FEATURE_FUSERS)


def test_attributes_and_shape(name, build_fuser, make_inputs):
    fuser = build_fuser(name).eval()
    assert fuser.stage == "feature"
    assert isinstance(fuser.has_attention, bool)
    ego, neighbours, mask = make_inputs()
    assert fuser(ego, neighbours, mask).shape == ego.shape
    # no neighbour slots at all
    assert fuser(ego, neighbours[:, :0], mask[:, :0]).shape == ego.shape


@pytest.mark.parametrize("train", [False, True])
def test_absent_garbage_changes_nothing(name, train, build_fuser, make_inputs):
    torch.manual_seed(0)
    fuser = build_fuser(name).train(train)
    ego, neighbours, mask = make_inputs()
    mask[:, 2] = False  # slot 2 is absent everywhere, so it can also be removed
    clean = torch.where(mask[:, :, None, None, None], neighbours, 0.0)
    noise = torch.randn_like(neighbours) * 1e6
    noise[..., 0, 0] = float("nan")
    noise[..., 1, 1] = float("inf")
    garbage = torch.where(mask[:, :, None, None, None], neighbours, noise)
    with torch.no_grad():
        reference = fuser(ego, clean, mask)
        assert torch.equal(fuser(ego, garbage, mask), reference)
        keep = [0, 1, 3]
        without = fuser(ego, clean[:, keep], mask[:, keep])
    assert torch.isfinite(reference).all()
    # removing the slot changes the reduction length, hence the float summation order (1 ulp)
    torch.testing.assert_close(without, reference, rtol=0, atol=1e-6)


def test_permutation_invariance(name, build_fuser, make_inputs):
    fuser = build_fuser(name).eval()
    ego, neighbours, mask = make_inputs()
    perm = torch.tensor([2, 0, 3, 1])
    with torch.no_grad():
        out = fuser(ego, neighbours, mask)
        permuted = fuser(ego, neighbours[:, perm], mask[:, perm])
    torch.testing.assert_close(permuted, out, rtol=1e-5, atol=1e-5)


def test_batch_equals_separate_calls(name, build_fuser, make_inputs):
    # eval mode: BatchNorm uses running statistics, so samples are independent
    fuser = build_fuser(name).eval()
    ego, neighbours, mask = make_inputs()
    with torch.no_grad():
        batched = fuser(ego, neighbours, mask)
        separate = torch.cat(
            [fuser(ego[i : i + 1], neighbours[i : i + 1], mask[i : i + 1]) for i in range(3)]
        )
    torch.testing.assert_close(batched, separate, rtol=1e-5, atol=1e-5)


def test_gradients_reach_all_parameters_and_inputs(name, build_fuser, make_inputs):
    fuser = build_fuser(name).train()
    ego, neighbours, mask = make_inputs()
    ego.requires_grad_(True)
    neighbours.requires_grad_(True)
    fuser(ego, neighbours, mask).square().sum().backward()
    for pname, p in fuser.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, pname
    assert ego.grad.abs().sum() > 0
    if name == "single":
        assert neighbours.grad is None or torch.all(neighbours.grad == 0)
        return
    # absent neighbours get exactly zero gradient, present ones a real one
    assert torch.all(neighbours.grad[~mask] == 0)
    assert neighbours.grad[mask].abs().sum() > 0


def test_wrong_channels_is_a_config_error(name, build_fuser, make_inputs):
    fuser = build_fuser(name, channels=8)
    ego, neighbours, mask = make_inputs(c=6)
    with pytest.raises(ConfigError, match=r"8 channels.*6 channels"):
        fuser(ego, neighbours, mask)


def test_mismatched_neighbour_shape_is_a_config_error(name, build_fuser, make_inputs):
    fuser = build_fuser(name)
    ego, neighbours, mask = make_inputs()
    with pytest.raises(ConfigError, match=r"\[3, 4, 8, 4, 6\]"):
        fuser(ego, neighbours[:, :, :, :4], mask)
    with pytest.raises(ConfigError, match="mask"):
        fuser(ego, neighbours, mask.float())


def test_module_calls_do_not_grow_with_batch_or_agents(name, build_fuser, make_inputs):
    """Vectorised: every submodule runs as often for 1 ego with 1 neighbour as for 3 egos with 4."""
    fuser = build_fuser(name).eval()
    calls: dict[str, int] = {}
    for mname, module in fuser.named_modules():
        module.register_forward_hook(lambda *_, key=mname: calls.__setitem__(key, calls.get(key, 0) + 1))

    def count(b, j):
        calls.clear()
        ego, neighbours, mask = make_inputs(b=b, j=j)
        mask[:] = True
        fuser(ego, neighbours, mask)
        return dict(calls)

    assert count(1, 1) == count(3, 4)
