"""conf/compensator/*.yaml: keys are exactly the constructor's arguments, and each builds."""

import inspect
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from latcoop.components.compensators.fase import FeatureAttentionSymbioticEstimation
from latcoop.components.compensators.kalman import KalmanCompensator
from latcoop.components.compensators.none import NoCompensation
from latcoop.components.compensators.syncnet import SyncNet
from latcoop.components.compensators.ve import VanillaEstimation
from latcoop.registry import check_arguments

CONF = Path(__file__).resolve().parents[2] / "conf" / "compensator"
CLASSES = {
    "none": NoCompensation,
    "ve": VanillaEstimation,
    "fase": FeatureAttentionSymbioticEstimation,
    "syncnet": SyncNet,
    "kalman": KalmanCompensator,
}


def resolved(name: str) -> dict:
    root = OmegaConf.create(
        {
            "encoder": {"channels": 8},
            "data": {"history": 3},
            "compensator": OmegaConf.load(CONF / f"{name}.yaml"),
        }
    )
    return OmegaConf.to_container(root.compensator, resolve=True)


def test_every_yaml_has_a_class_and_back():
    assert sorted(p.stem for p in CONF.glob("*.yaml")) == sorted(CLASSES)


@pytest.mark.parametrize("name", sorted(CLASSES))
def test_yaml_keys_are_the_constructor_arguments(name):
    cfg = resolved(name)
    assert cfg.pop("name") == name
    cls = CLASSES[name]
    accepted = [n for n in inspect.signature(cls.__init__).parameters if n != "self"]
    assert sorted(cfg) == sorted(accepted)
    check_arguments(cls, cfg, where=f"compensator '{name}'", prefix="compensator")
    cls(**cfg)


def test_table_1_ablations_are_expressible():
    """A-F of the paper's Table 1 from the shipped YAMLs plus overrides."""
    rows = {
        "A": ("ve", {"scales": 1, "time_modulation": True}),
        "B": ("ve", {}),
        "C": ("ve", {"time_modulation": True}),
        "D": ("syncnet", {"scales": 1}),
        "E": ("fase", {}),
        "F": ("syncnet", {}),
    }
    for _row, (name, overrides) in rows.items():
        cfg = resolved(name)
        cfg.pop("name")
        cfg.update(overrides)
        module = CLASSES[name](**cfg)
        assert len(module.cell_feature.gates.convs) == cfg["scales"]
        assert (module.modulate_feature is not None) == cfg["time_modulation"]
        assert hasattr(module, "cell_attention") == (name != "ve")
