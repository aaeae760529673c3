"""``bev_flow``: starts equal to none, moves content forward along tau x velocity, clears what it
left, and its velocity learns the tracks' future (``model.motion_weight``)."""

import pytest
import torch
from test_learning import K as BLOB_K
from test_learning import moving_blobs

from latcoop.components.compensators.bev_flow import BEVFlow
from latcoop.components.compensators.none import NoCompensation
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.registry import REGISTRY
from latcoop.model.flow_loss import motion_loss

C, K = 8, 3


def build(**kwargs) -> BEVFlow:
    torch.manual_seed(0)
    return BEVFlow(**{"channels": C, "history": K, "width": 8, "levels": 2, **kwargs})


def set_velocity(module: BEVFlow, cells_per_frame: tuple[float, float]) -> None:
    """A constant velocity through the last layer's bias (weights zero), in cells per frame."""
    with torch.no_grad():
        module.velocity.weight.zero_()
        module.velocity.bias.copy_(torch.atanh(torch.tensor(cells_per_frame) / module.max_flow))


def test_registered():
    assert REGISTRY.get("compensator", "bev_flow") is BEVFlow


@pytest.mark.parametrize("ego", [True, False])
def test_starts_equal_to_none(ego, make_inputs):
    history, ego_map = make_inputs(E=4, k=K, C=C, h=16, w=16)
    tau = torch.tensor([0, 1, 4, 10])
    out = build(ego=ego)(history, tau, ego_map)
    assert torch.allclose(out.feature, NoCompensation(C, K)(history, tau, ego_map).feature, atol=1e-6)
    assert torch.equal(out.displacement, torch.zeros(4, 2, 16, 16))


def test_moves_content_forward_by_tau_times_the_velocity_and_clears_behind(make_inputs):
    """1 cell per frame in x: at tau = 3 the cell at column x holds the newest map's column x - 3,
    and the first three columns, which everything left, hold the learnt empty feature."""
    history, ego = make_inputs(E=2, k=K, C=C, h=10, w=10)
    module = build()
    set_velocity(module, (1.0, 0.0))
    with torch.no_grad():
        module.empty.fill_(0.5)
    out = module(history, torch.tensor([3, 0]), ego)
    newest = history[:, -1]
    assert torch.allclose(out.feature[0, :, :, 3:], newest[0, :, :, :-3], atol=1e-4)
    assert torch.allclose(out.feature[0, :, :, :3], torch.full_like(out.feature[0, :, :, :3], 0.5), atol=1e-4)
    assert torch.equal(out.feature[1], newest[1])  # tau = 0: the message as it is
    assert torch.allclose(out.displacement[0, 0], torch.full((10, 10), 3.0), atol=1e-4)


def test_links_do_not_influence_each_other(make_inputs):
    """At evaluation (batch norm's running statistics; in training its batch couples the links)."""
    history, ego = make_inputs(E=4, k=K, C=C, h=8, w=8)
    module = build().eval()
    torch.nn.init.normal_(module.velocity.weight, std=0.3)
    tau = torch.tensor([1, 2, 5, 0])
    together = module(history, tau, ego).feature
    alone = torch.cat([module(history[i : i + 1], tau[i : i + 1], ego[i : i + 1]).feature for i in range(4)])
    assert torch.allclose(together, alone, atol=1e-5)


@pytest.mark.parametrize("key, value, said", [("width", 0, "width=0"), ("levels", -1, "levels=-1"),
                                              ("max_flow", 0.0, "max_flow=0.0"), ("moving_weight", 0.5, "moving_weight=0.5")])
def test_bad_config_is_one_line(key, value, said):
    with pytest.raises(ConfigError, match=said):
        build(**{key: value})


def test_bad_shapes_are_data_errors(make_inputs):
    history, ego = make_inputs(E=2, k=K, C=C, h=8, w=8)
    with pytest.raises(DataError, match="history"):
        build()(history[:, :2], torch.tensor([1, 1]), ego)


def blob_motion(history: torch.Tensor, tau: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The blobs' forward motion as ``forward_motion`` gives it (x, y metres and covered), with
    cells of 1 m: the newest blob's cells (> 0.1) move by the centre's shift between them."""
    def centre(maps):  # [n, 1, S, S] -> [n, 2] (x, y)
        grid = torch.arange(maps.shape[-1], dtype=torch.float32) + 0.5
        total = maps.sum((1, 2, 3))
        return torch.stack([(maps.sum(2)[:, 0] * grid).sum(-1), (maps.sum(3)[:, 0] * grid).sum(-1)], 1) / total[:, None]
    shift = centre(target) - centre(history[:, -1])
    covered = (history[:, -1] > 0.1).float()
    return torch.cat([shift[:, :, None, None] * covered, covered], 1)


def test_velocity_learns_the_tracks_future():
    """Blobs moving 1 cell per frame in four directions: 300 steps of the motion loss alone bring
    the displacement error on the blob's cells below a tenth of the untrained (zero) estimate's,
    and the moved map nearer the blob's true position than the stale one."""
    torch.manual_seed(0)
    module = BEVFlow(channels=1, history=BLOB_K, width=16, levels=2, ego=False)
    size = 12.0  # a 12-cell map of 1 m cells: range 6 m
    generator = torch.Generator().manual_seed(0)
    optimiser = torch.optim.Adam(module.parameters(), lr=3e-3)
    for _ in range(300):
        history, tau, target = moving_blobs(32, generator)
        loss = motion_loss(module(history, tau, torch.zeros_like(target)).displacement, blob_motion(history, tau, target), size / 2, 0.1, tau)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    history, tau, target = moving_blobs(256, torch.Generator().manual_seed(1))
    truth = blob_motion(history, tau, target)
    with torch.no_grad():
        out = module(history, tau, torch.zeros_like(target))
        trained = motion_loss(out.displacement, truth, size / 2, 0.0, tau)
        untrained = motion_loss(torch.zeros_like(out.displacement), truth, size / 2, 0.0, tau)
    assert trained < 0.1 * untrained, (trained, untrained)
    assert (out.feature - target).square().mean() < (history[:, -1] - target).square().mean()


def test_sender_source_moves_by_the_velocity_it_is_handed(make_inputs):
    """source=grid: the displacement is tau times the velocity the pipeline hands over (the senders'
    own, in the ego's frame); without one it refuses in one paragraph."""
    history, ego = make_inputs(E=2, k=K, C=C, h=10, w=10)
    module = build(source="grid", z_cells=4, stride=4)
    velocity = torch.zeros(2, 2, 10, 10)
    velocity[:, 0] = 1.0
    out = module(history, torch.tensor([2, 3]), ego, velocity=velocity)
    assert torch.allclose(out.displacement[:, 0, 0, 0], torch.tensor([2.0, 3.0]))
    assert torch.allclose(out.feature[0, :, :, 2:], history[0, -1, :, :, :-2], atol=1e-5)
    with pytest.raises(DataError, match="velocity"):
        module(history, torch.tensor([2, 3]), ego)


def test_sent_channels_are_counted_in_the_message(tmp_path):
    from helpers import compose_config

    from latcoop.latency.message_size import message_bytes

    base = ["fuser=disconet", "compensator=bev_flow"]
    receiver = message_bytes(compose_config(base, tmp_path))
    sender = message_bytes(compose_config([*base, "compensator.source=grid"], tmp_path))
    channels = compose_config(base, tmp_path).encoder.channels
    assert sender == receiver * (channels + 2) // channels  # two velocity channels more
