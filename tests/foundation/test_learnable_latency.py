"""`latcoop fit compensator=syncnet` must train under a latency it can learn from."""

import logging

import pytest
from helpers import compose_config

from latcoop.run.fit_config import with_learnable_latency


@pytest.mark.parametrize(
    "overrides, channel, said",
    [
        (["compensator=syncnet", "fuser=disconet"], "exponential", "trains under channel=exponential"),
        (["method=disconet_ve"], "exponential", "trains under channel=exponential"),
        (["compensator=syncnet", "channel=ideal"], "ideal", "learns nothing"),
        (["compensator=syncnet", "channel=fixed", "channel.tau=3"], "fixed", None),
        (["compensator=syncnet", "callbacks=curriculum"], "ideal", None),
        (["compensator=none"], "ideal", None),
        (["method=late_kalman"], "ideal", None),
    ],
)
def test_learnable_compensators_get_a_latency(overrides, channel, said, tmp_path, caplog):
    cfg = compose_config(overrides, tmp_path)
    with caplog.at_level(logging.INFO, logger="latcoop"):
        out = with_learnable_latency(cfg, overrides)
    assert out.channel.name == channel
    lines = [r.getMessage() for r in caplog.records]
    if said is None:
        assert not lines
    else:
        assert len(lines) == 1 and said in lines[0]
    assert cfg.channel.name == "ideal" or channel != "exponential"  # the input config is not modified
