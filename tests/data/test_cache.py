"""The scene cache: reuse, config keys, corrupt / other-version / tampered files, atomic writes."""

from __future__ import annotations

import os
import zipfile

import numpy as np
import pytest

from latcoop.core.errors import DataError
from latcoop.data.world import cache as cache_mod
from latcoop.data.world.cache import (
    CorruptSceneWarning,
    cache_root,
    ensure_scene,
    read_scene,
    save_scene,
    scene_path,
)
from latcoop.data.world.config import world_config

MICRO = dict(
    frames=4,
    town={"blocks": 1, "block_size": 24.0},
    traffic={"moving": 2, "parked": 2},
    agents={"vehicles": 1, "rsu": True},
    lidar={"channels": 8, "azimuth_step": 3.0, "max_range": 40.0},
    grid={"range": 32.0, "cell": 2.0, "z_cells": 2, "z_min": 0.2, "z_max": 4.2},
)


@pytest.fixture
def micro():
    return world_config(**MICRO)


def test_second_run_reuses_the_file(micro, tmp_path):
    path, first, generated = ensure_scene(micro, tmp_path, "train", 0, 0)
    assert generated and path.exists()
    stamp = path.stat().st_mtime_ns
    path2, again, generated2 = ensure_scene(micro, tmp_path, "train", 0, 0)
    assert path2 == path and not generated2 and path.stat().st_mtime_ns == stamp
    assert all(np.array_equal(first[k], again[k]) for k in first)
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary files left behind


def test_changed_config_gets_another_key(micro, tmp_path):
    other = world_config(**{**MICRO, "lidar": {**MICRO["lidar"], "channels": 9}})
    assert other.key() != micro.key()
    assert scene_path(tmp_path, other, "train", 0, 0) != scene_path(tmp_path, micro, "train", 0, 0)
    assert world_config(**MICRO).key() == micro.key()


def _corrupt_bytes(path):
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)
    path.write_bytes(bytes(data))


def _truncate(path):
    path.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 3])


def _other_version(path):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["__format__"] = np.array(0)
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


def _tampered(path):
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["car_boxes"] = arrays["car_boxes"] + 1.0  # readable, right version, wrong content
    with open(path, "wb") as handle:
        np.savez(handle, **arrays)


@pytest.mark.parametrize("damage", [_corrupt_bytes, _truncate, _other_version, _tampered])
def test_bad_files_are_detected_and_regenerated(micro, tmp_path, damage):
    path, original, _ = ensure_scene(micro, tmp_path, "val", 1, 0)
    damage(path)
    with pytest.raises(DataError):
        read_scene(path, micro.key())
    with pytest.warns(CorruptSceneWarning, match="Regenerating"):
        _, scene, generated = ensure_scene(micro, tmp_path, "val", 1, 0)
    assert generated
    assert all(np.array_equal(original[k], scene[k]) for k in original)
    read_scene(path, micro.key())  # the rewritten file verifies


def test_file_of_another_config_is_not_loaded(micro, tmp_path):
    path, scene, _ = ensure_scene(micro, tmp_path, "test", 2, 0)
    with pytest.raises(DataError, match="another world config"):
        read_scene(path, "0" * 16)


def test_a_file_copied_over_another_scene_is_caught_and_regenerated(micro, tmp_path):
    first, scene_0, _ = ensure_scene(micro, tmp_path, "train", 0, 0)
    second, scene_1, _ = ensure_scene(micro, tmp_path, "train", 0, 1)
    second.write_bytes(first.read_bytes())  # same world key and a valid checksum: only the identity differs
    with pytest.raises(DataError, match="holds scene train-seed0-0000, not train-seed0-0001"):
        read_scene(second, micro.key(), second.stem)
    with pytest.warns(CorruptSceneWarning, match="copied over another"):
        _, again, generated = ensure_scene(micro, tmp_path, "train", 0, 1)
    assert generated and all(np.array_equal(scene_1[k], again[k]) for k in scene_1)


def test_interrupted_write_leaves_nothing(micro, tmp_path, monkeypatch):
    path = scene_path(tmp_path, micro, "train", 0, 3)

    def explode(handle, **arrays):
        handle.write(b"half a file")
        raise KeyboardInterrupt

    monkeypatch.setattr(cache_mod.np, "savez_compressed", explode)
    with pytest.raises(KeyboardInterrupt):
        save_scene(path, {"a": np.zeros(3)}, micro.key())
    assert not path.exists() and list(path.parent.iterdir()) == []


def test_cache_root_from_setting_env_and_unusable_paths(tmp_path, monkeypatch):
    assert cache_root(tmp_path / "a") == tmp_path / "a"
    monkeypatch.setenv("LATCOOP_CACHE", str(tmp_path / "env"))
    assert cache_root(None) == tmp_path / "env" and (tmp_path / "env").is_dir()
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(DataError, match=str(blocker / "sub")):
        cache_root(blocker / "sub")


def test_npz_is_a_zip_with_meta(micro, tmp_path):
    path, _, _ = ensure_scene(micro, tmp_path, "train", 0, 1)
    names = zipfile.ZipFile(path).namelist()
    assert {"__format__.npy", "__key__.npy", "__checksum__.npy", "bev.npy"} <= set(names)
    assert os.path.getsize(path) > 0


def test_written_files_get_the_usual_mode_not_mkstemps_0600(micro, tmp_path):
    from latcoop.core.files import atomic_write_text

    umask = os.umask(0o022)
    try:
        path, _, _ = ensure_scene(micro, tmp_path, "train", 0, 0)
        text = atomic_write_text(tmp_path / "results.json", "{}")
        assert path.stat().st_mode & 0o777 == 0o644 and text.stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(umask)


def _arrays(path):
    with np.load(path, allow_pickle=False) as data:
        return {name: data[name] for name in data.files}


def test_scenes_made_on_every_core_equal_scenes_made_one_by_one(micro, tmp_path, monkeypatch):
    jobs = [("train", 0, 0), ("train", 0, 1), ("val", 1, 0), ("test", 2, 0)]
    serial = [ensure_scene(micro, tmp_path / "serial", *job, load=False)[0] for job in jobs]
    started = []
    real_pool = cache_mod.ProcessPoolExecutor

    def pool(*args, **kwargs):
        started.append(args[0])
        return real_pool(*args, **kwargs)

    monkeypatch.setattr(cache_mod, "PARALLEL_AFTER_S", 0.0)  # the micro world is fast: force the pool
    monkeypatch.setattr(cache_mod, "ProcessPoolExecutor", pool)
    monkeypatch.setattr(cache_mod.os, "sched_getaffinity", lambda _: {0, 1}, raising=False)
    parallel = cache_mod.ensure_scenes(micro, tmp_path / "parallel", jobs)
    assert started == [2]  # the first scene in this process, the other three on two workers
    assert [p.name for p in parallel] == [p.name for p in serial]
    for a, b in zip(serial, parallel, strict=True):
        one, other = _arrays(a), _arrays(b)
        assert one.keys() == other.keys() and all(np.array_equal(one[k], other[k]) for k in one)


def test_ensure_scenes_verifies_present_files_and_stays_in_process_for_fast_worlds(micro, tmp_path, monkeypatch):
    jobs = [("train", 0, 0), ("train", 0, 1)]
    first = ensure_scene(micro, tmp_path, *jobs[0], load=False)[0]
    first.write_bytes(b"not a scene")
    monkeypatch.setattr(cache_mod, "ProcessPoolExecutor", None)  # a pool would fail: none may start
    monkeypatch.setattr(cache_mod, "PARALLEL_AFTER_S", 1e9)
    with pytest.warns(CorruptSceneWarning, match="unreadable"):
        paths = cache_mod.ensure_scenes(micro, tmp_path, jobs)
    assert all(read_scene(p, micro.key(), p.stem) for p in paths)
