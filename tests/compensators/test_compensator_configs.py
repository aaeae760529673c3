"""The paper's Table 1 ablations (rows A-F) from the shipped conf/compensator/ YAMLs plus overrides.
(That every YAML states exactly its constructor's arguments and builds: foundation/test_component_contract.py.)"""

from omegaconf import OmegaConf

from latcoop.core import registry
from latcoop.core.presets import preset


def resolved(name: str) -> dict:
    node = preset("compensator", name, encoder={"channels": 8}, data={"history": 3})  # and the root latency block
    return OmegaConf.to_container(node, resolve=True)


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
        cfg.update(overrides)
        module = registry.build("compensator", cfg)
        assert len(module.cell_feature.gates.convs) == cfg["scales"]
        assert (module.modulate_feature is not None) == cfg["time_modulation"]
        assert hasattr(module, "cell_attention") == (name != "ve")


def test_the_recurrent_yamls_build_on_each_other():
    """fase.yaml is ve.yaml with its own name, syncnet.yaml fase.yaml with time modulation on: one
    file states the recurrent arguments, and the classes agree with the files."""
    ve, fase, syncnet = (resolved(name) for name in ("ve", "fase", "syncnet"))
    assert {**ve, "name": "fase"} == fase
    assert {**fase, "name": "syncnet", "time_modulation": True} == syncnet
    assert ve["time_modulation"] is False
    built = registry.build("compensator", {**syncnet, "time_modulation": None})  # the class's own default
    assert built.time_modulation and not registry.build("compensator", {**fase, "time_modulation": None}).time_modulation
