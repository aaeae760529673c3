"""model.init_from (the two-stage recipe's warm start) says what it loaded and what it skipped."""

from __future__ import annotations

import torch
from helpers import compose_config

from latcoop.build import build_model


def test_init_from_another_architecture_says_what_it_skipped(tmp_path, caplog):
    import logging

    base = ["data=random", "data.grid.cell=2.0", "fuser=disconet"]
    other = build_model(compose_config([*base, "encoder.widths=[8,24]"], tmp_path))
    path = tmp_path / "other.ckpt"
    torch.save({"state_dict": other.state_dict(), "hyper_parameters": {}}, path)
    with caplog.at_level(logging.INFO, logger="latcoop"):
        build_model(compose_config([*base, "compensator=syncnet", f"model.init_from={path}"], tmp_path))
    (record,) = [r for r in caplog.records if "model.init_from" in r.getMessage()]
    assert record.levelno == logging.WARNING and "another shape were skipped" in record.getMessage()
    assert "fresh: " in record.getMessage() and "compensator" in record.getMessage()
