"""Training and detection under mixed precision (``trainer.precision=bf16-mixed`` on the CPU).

Under CPU autocast a convolution returns bfloat16 while warped maps stay float32, and the CPU's
``index_put`` refuses mixed dtypes: before ``latcoop.core.tensors.put_rows`` every intermediate-fusion
method failed at its first batch.
"""

from __future__ import annotations

import pytest
import torch
from helpers import compose_config
from test_wiring import BASE, first_batch

from latcoop.cli.main import config_groups
from latcoop.core.tensors import put_rows
from latcoop.run.build import build_model


def test_put_rows_promotes_to_the_wider_dtype():
    dest = torch.zeros(3, 2)
    values = torch.tensor([[1.5, -2.0]], dtype=torch.bfloat16)
    index = (torch.tensor([1]),)
    out = put_rows(dest, index, values)
    assert out.dtype == torch.float32 and dest.abs().sum() == 0  # out of place
    assert torch.equal(out, torch.tensor([[0.0, 0.0], [1.5, -2.0], [0.0, 0.0]]))
    back = put_rows(dest.to(torch.bfloat16), index, values.float())
    assert back.dtype == torch.float32 and torch.equal(back, out)


def _losses(cfg, batch, autocast: bool) -> tuple[dict, torch.nn.Module]:
    torch.manual_seed(0)
    model = build_model(cfg)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
        losses = model._losses(batch, model(batch))
    losses["loss"].backward()
    return losses, model


@pytest.mark.parametrize(
    "overrides",
    [["fuser=disconet", f"compensator={c}"] for c in config_groups()["compensator"] if c != "kalman"]
    + [[f"fuser={f}"] for f in ("early", "v2vnet", "attention")]
    + [["fuser=late", "compensator=kalman"]],
    ids=lambda o: "+".join(v.split("=")[1] for v in o),
)
def test_a_train_step_under_bf16_autocast_matches_float32(overrides, tmp_path):
    cfg = compose_config([*BASE, *overrides, "channel=fixed", "channel.tau=2"], tmp_path)
    batch = first_batch(cfg)
    full, _ = _losses(cfg, batch, autocast=False)
    mixed, model = _losses(cfg, batch, autocast=True)
    assert torch.isfinite(mixed["loss"])
    # bfloat16 keeps ~3 significant digits: the same model's loss agrees to a few percent
    assert mixed["loss"].item() == pytest.approx(full["loss"].item(), rel=0.05)
    trainable = [p for p in model.parameters() if p.requires_grad]
    assert trainable and all(p.grad is not None and torch.isfinite(p.grad).all() for p in trainable)
    model.eval()
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        detections = model.detect(batch)
    assert detections.boxes.dtype == torch.float32 and torch.isfinite(detections.boxes).all()


@pytest.mark.parametrize("precision, supported, warns", [
    ("bf16-mixed", False, True), ("bf16-mixed", True, False), ("32-true", False, False),
])
def test_bf16_on_a_cpu_without_bfloat16_instructions_says_so(precision, supported, warns, monkeypatch, caplog):
    import lightning as L

    from latcoop.run.build import warn_emulated_bf16

    monkeypatch.setattr(torch.ops.mkldnn, "_is_mkldnn_bf16_supported", lambda: supported)
    trainer = L.Trainer(accelerator="cpu", precision=precision, logger=False, enable_progress_bar=False,
                        enable_checkpointing=False, enable_model_summary=False)
    assert warn_emulated_bf16(trainer) is warns
    assert ("emulates" in caplog.text) is warns
