"""Bad V2X-Sim input: each mistake is a DataError naming the path and what was expected."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from v2xsim_fixture import GRID, SCENES

from latcoop.core.errors import DataError
from latcoop.data.v2xsim import V2XSimDataModule
from latcoop.latency.channel.ideal import IdealChannel


@pytest.fixture
def copy(v2xsim, tmp_path):
    """A private copy of the fixture's train split that a test may damage."""
    root = tmp_path / "data"
    shutil.copytree(v2xsim.root / "train", root / "train")
    return root


def load(root, tmp_path, **kwargs):
    scenes = SCENES if "scenes" not in kwargs else kwargs.pop("scenes")
    dm = V2XSimDataModule(IdealChannel(), None if root is None else str(root), GRID, max_tau=2, cache_dir=str(tmp_path / "cache"), scenes=scenes, agents=4, **kwargs)
    return dm.load_split("train")


def test_missing_root(tmp_path):
    missing = tmp_path / "nowhere"
    with pytest.raises(DataError, match="does not exist") as err:
        load(missing, tmp_path)
    assert str(missing) in str(err.value) and "agent<a>" in str(err.value)


def test_unset_root(tmp_path):
    with pytest.raises(DataError, match="data.root is not set"):
        load(None, tmp_path)


def test_missing_agent_folder(copy, tmp_path):
    shutil.rmtree(copy / "train" / "agent2")
    with pytest.raises(DataError) as err:
        load(copy, tmp_path)
    assert str(copy / "train" / "agent2") in str(err.value) and "agent0 (the RSU) to agent3" in str(err.value)


def test_truncated_file(copy, tmp_path):
    path = copy / "train" / "agent1" / "0_3" / "0.npy"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError) as err:
        load(copy, tmp_path)
    assert str(path) in str(err.value) and "truncated" in str(err.value) and "create_data_det.py" in str(err.value)


def test_wrong_format_file(copy, tmp_path):
    path = copy / "train" / "agent1" / "0_2" / "0.npy"
    path.write_text("not a numpy file\n")
    with pytest.raises(DataError) as err:
        load(copy, tmp_path)
    assert str(path) in str(err.value) and "Expected" in str(err.value)


def test_dict_without_the_detection_keys(copy, tmp_path):
    path = copy / "train" / "agent1" / "0_2" / "0.npy"
    np.save(path, {"voxel_indices_0": np.zeros((0, 3), np.int32)}, allow_pickle=True)
    with pytest.raises(DataError) as err:
        load(copy, tmp_path)
    assert str(path) in str(err.value) and "trans_matrices" in str(err.value)


def test_grid_that_does_not_fit_the_data(copy, tmp_path):
    dm = V2XSimDataModule(IdealChannel(), str(copy), {"range": 32.0, "cell": 2.0, "z_cells": 5}, cache_dir=str(tmp_path / "c"), scenes=SCENES, agents=4)
    with pytest.raises(DataError, match="data.grid"):
        dm.load_split("train")


def test_scene_not_on_disk(copy, tmp_path):
    with pytest.raises(DataError, match="Scene 7 has no frame folders"):
        load(copy, tmp_path, scenes={"train": [7], "val": [1], "test": [5]})


@pytest.mark.parametrize("split_dir", ["../elsewhere", "/abs/train", ""])
def test_split_folders_stay_inside_the_root(v2xsim, split_dir):
    from latcoop.core.errors import ConfigError

    with pytest.raises(ConfigError, match="inside data.root"):
        V2XSimDataModule(IdealChannel(), str(v2xsim.root), GRID, scenes=SCENES, agents=4, split_dirs={"train": split_dir})
