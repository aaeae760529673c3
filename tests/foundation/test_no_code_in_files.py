"""No file latcoop reads can run code: each reader meets a file whose pickle (or YAML tag) would
create a marker file when loaded unsafely, refuses it in one paragraph, and the marker never appears."""

from __future__ import annotations

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from latcoop.core.errors import DataError
from latcoop.core.safe_npy import UnsafePickle, load_npy
from latcoop.data.v2xsim.format import load_record
from latcoop.data.world.cache import read_scene
from latcoop.model.checkpoints import load_checkpoint
from latcoop.model.predictions import load_predictions


class Marker:
    """Unpickled, it creates ``path`` (what a malicious file would do with any other call)."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.fixture
def marker(tmp_path) -> Path:
    return tmp_path / "MARKER"


def test_the_unsafe_pickle_would_run_code_if_loaded_naively(tmp_path, marker):
    """The check of every test below: loading these payloads without a restriction creates the marker."""
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"a": Marker(marker)}))
    pickle.loads(path.read_bytes())
    assert marker.exists()


def test_checkpoints_are_read_with_weights_only(tmp_path, marker):
    path = tmp_path / "last.ckpt"
    torch.save({"state_dict": {}, "hyper_parameters": {"config": Marker(marker)}}, path)
    with pytest.raises(DataError):
        load_checkpoint(path)
    assert not marker.exists()


def test_predictions_are_read_with_weights_only(tmp_path, marker):
    path = tmp_path / "predictions.pt"
    torch.save({"records": [Marker(marker)]}, path)
    with pytest.raises(DataError):
        load_predictions(path)
    assert not marker.exists()


def test_scene_files_refuse_pickled_arrays(tmp_path, marker):
    path = tmp_path / "scene.npz"
    np.savez(path, __format__=np.array(1), boxes=np.array([Marker(marker)], dtype=object))
    with pytest.raises(DataError, match="unreadable"):
        read_scene(path, "key")
    assert not marker.exists()


def test_v2xsim_files_build_only_arrays_and_plain_data(tmp_path, marker):
    good = tmp_path / "0_0.npy"
    np.save(good, {"voxel_indices_0": np.zeros((2, 3), np.int64), "num_sensor": 5, "name": "a"}, allow_pickle=True)
    record = load_npy(good).item()
    assert record["num_sensor"] == 5 and record["voxel_indices_0"].shape == (2, 3)
    evil = tmp_path / "1_0.npy"
    np.save(evil, {"voxel_indices_0": Marker(marker)}, allow_pickle=True)
    with pytest.raises(UnsafePickle, match=r"io\.open.*refused"):
        load_npy(evil)
    with pytest.raises(DataError, match="cannot be read"):
        load_record(evil)
    assert not marker.exists()


def test_run_configs_are_read_without_python_tags(tmp_path, marker):
    """config.yaml of a run folder (`latcoop show` re-reads it): YAML's python tags are not executed."""
    path = tmp_path / "config.yaml"
    path.write_text(f"data: !!python/object/apply:os.mkdir ['{marker}']\n")
    try:
        OmegaConf.load(path)
    except Exception:  # OmegaConf's loader is yaml's safe one: an unknown tag is an error
        pass
    assert not marker.exists() and not os.path.isdir(marker)
