"""``box_flow``: each sender's detected car is moved, in its newest received map, to where its track
predicts it now; nothing else moves, tau = 0 returns the message, and its boxes are counted in the
message."""

import pytest
import torch

from latcoop.components.compensators.box_flow import BoxFlow
from latcoop.core.errors import ConfigError, DataError
from latcoop.core.records import Detections
from latcoop.core.registry import REGISTRY

C, K, H = 4, 3, 16  # 16 x 16 cells of 2 m: range 16 m
RANGE = 16.0


def build(**kwargs) -> BoxFlow:
    return BoxFlow(**{"channels": C, "history": K, "range_m": RANGE, "frame_s": 0.2, "margin": 0.0, "min_speed": 0.0, **kwargs})


def car_track(x0: float, speed: float, y: float = 1.0) -> Detections:
    """One link, one car (4 x 2 m, heading +x) detected in each of the k frames at speed m/s."""
    xs = torch.tensor([x0 + speed * 0.2 * q for q in range(K)])
    boxes = torch.zeros(1, K, 1, 5)
    boxes[0, :, 0, 0], boxes[0, :, 0, 1], boxes[0, :, 0, 2], boxes[0, :, 0, 3] = xs, y, 3.9, 1.9
    return Detections(boxes=boxes, scores=torch.ones(1, K, 1), mask=torch.ones(1, K, 1, dtype=torch.bool))


def map_with_car(x: float, y: float = 1.0) -> torch.Tensor:
    """[1, K, C, H, H]: zeros but the two cells of a car centred at (x, y) in the newest frame."""
    history = torch.zeros(1, K, C, H, H)
    row, col = int((y + RANGE) // 2), int((x + RANGE) // 2)
    history[0, -1, :, row, col - 1 : col + 1] = 1.0
    return history


def test_registered_with_no_weights():
    assert REGISTRY.get("compensator", "box_flow") is BoxFlow
    assert not list(build().parameters())


def test_moves_the_car_by_its_track_and_nothing_else():
    """10 m/s along x, tau = 5 (1 s): the car's cells land about 10 m (5 cells) further; the cells
    it left are cleared, and the car's content is kept."""
    module = build()
    history = map_with_car(-6.0)
    out = module(history, torch.tensor([5]), torch.zeros(1, C, H, H), boxes=car_track(-6.0 - 0.4 * 10, 10.0))
    moved = out.feature[0]  # [C, H, W]
    columns = moved.sum((0, 1))  # [W]: where the car's mass is
    centre = float((columns * (torch.arange(H) + 0.5)).sum() / columns.sum()) * 2 - RANGE
    assert abs(centre - 4.0) < 1.5  # -6 m + ~10 m (the filter's velocity after 3 frames is a little short)
    assert moved[:, :, 4:6].abs().sum() < 1e-4  # vacated
    assert 0.9 < float(moved.max()) <= 1.0 + 1e-5  # the car outweighs the road it lands on (moving_weight)


def test_tau_zero_and_no_boxes_return_the_message():
    module = build()
    history = map_with_car(-6.0)
    none = Detections(boxes=torch.zeros(1, K, 0, 5), scores=torch.zeros(1, K, 0), mask=torch.zeros(1, K, 0, dtype=torch.bool))
    assert torch.equal(module(history, torch.tensor([0]), history[:, 0], boxes=car_track(-10.0, 10.0)).feature, history[:, -1])
    assert torch.equal(module(history, torch.tensor([5]), history[:, 0], boxes=none).feature, history[:, -1])


def test_low_scores_are_not_moved():
    module = build(score_min=0.5)
    history, track = map_with_car(-6.0), car_track(-10.0, 10.0)
    track.scores.fill_(0.4)
    assert torch.equal(module(history, torch.tensor([5]), history[:, 0], boxes=track).feature, history[:, -1])


def test_missing_boxes_and_bad_config_are_one_line():
    history = map_with_car(-6.0)
    with pytest.raises(DataError, match="needs each sender's detections"):
        build()(history, torch.tensor([5]), history[:, 0])
    with pytest.raises(ConfigError, match="score_min"):
        build(score_min=1.5)
    with pytest.raises(ConfigError, match="margin"):
        build(margin=-1.0)


def test_the_pipeline_hands_it_each_senders_detections(tmp_path):
    """Through the model: the senders' own boxes (their encoder and head alone), [E, k, D, 5]."""
    from helpers import compose_config

    from latcoop.run.build import build_datamodule, build_model

    cfg = compose_config(["data=tiny", "method=disconet_box_flow", "channel=fixed", "channel.tau=2"], tmp_path)
    model = build_model(cfg).eval()
    dm = build_datamodule(cfg)
    dm.setup("validate")
    batch = next(iter(dm.val_dataloader()))
    seen = {}
    original = model.compensator.forward

    def spy(history, tau, ego, attention_fn=None, boxes=None, gaps=None):
        seen["boxes"], seen["gaps"] = boxes, gaps
        return original(history, tau, ego, boxes=boxes, gaps=gaps)

    model.compensator.forward = spy
    with torch.no_grad():
        model(batch)
    e = int(batch.neighbour_mask.sum())
    assert seen["boxes"].boxes.shape[:2] == (e, cfg.data.history) and seen["boxes"].boxes.shape[-1] == 5
    assert torch.equal(seen["gaps"], torch.ones(e, cfg.data.history, dtype=seen["gaps"].dtype))  # a window: consecutive


def test_its_boxes_are_counted_in_the_message(tmp_path):
    from helpers import compose_config

    from latcoop.latency.message_size import boxes_message_bytes, message_bytes

    none = message_bytes(compose_config(["fuser=disconet"], tmp_path))
    cfg = compose_config(["fuser=disconet", "compensator=box_flow"], tmp_path)
    assert message_bytes(cfg) == none + boxes_message_bytes(cfg.head.max_detections)
