"""The model zoo (``ckpt_path=zoo:<name>``): every shipped checkpoint is the file its index names,
fits today's code, and reproduces the values the index stored when it was built."""

from __future__ import annotations

import hashlib
import json

import pytest

from latcoop.cli.main import main
from latcoop.core.errors import DataError
from latcoop.model.zoo import FOLDER, entries, resolve
from latcoop.run.build import model_from_checkpoint

ZOO = entries()
pytestmark = pytest.mark.skipif(not ZOO, reason="this copy ships no zoo")


def test_the_zoo_is_small_and_every_file_is_the_one_indexed():
    sizes = []
    for name, entry in ZOO.items():
        data = (FOLDER / entry["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == entry["sha256"], name
        sizes.append(len(data))
    assert sum(sizes) <= 20e6


@pytest.mark.parametrize("name", sorted(ZOO))
def test_every_entry_fits_todays_code(name):
    """An entry whose architecture no longer matches the code fails here, not for the user."""
    model = model_from_checkpoint(str(resolve(f"zoo:{name}")))
    assert sum(p.numel() for p in model.parameters()) == ZOO[name]["parameters"]


@pytest.mark.parametrize("name", ["bev_flow_e2e", pytest.param("disconet", marks=pytest.mark.slow)])
def test_an_entry_reproduces_its_stored_values(name, tmp_path):
    check = ZOO[name]["check"]
    assert main(["test", f"ckpt_path=zoo:{name}", *check["overrides"], f"hydra.run.dir={tmp_path}/run"]) == 0
    metrics = json.loads((tmp_path / "run" / "results.json").read_text())["metrics"]
    for key in ("ap@0.5", "ap@0.7"):
        assert metrics[f"test/{key}"] == pytest.approx(check[key], abs=1e-6), key


def test_an_unknown_entry_names_the_known_ones():
    with pytest.raises(DataError, match="Did you mean 'disconet'"):
        resolve("zoo:disconett")


def test_the_tour_shows_the_effect(tmp_path):
    """`make tour` in small: on the first 2 test batches latency costs the zoo's DiscoNet AP, and
    bev_flow end to end wins some of it back (its stored value at tau 5)."""
    check = ZOO["disconet"]["check"]
    at_zero = [o.replace("channel.tau=5", "channel.tau=0") for o in check["overrides"]]
    assert main(["test", "ckpt_path=zoo:disconet", *at_zero, f"hydra.run.dir={tmp_path}/run"]) == 0
    no_latency = json.loads((tmp_path / "run" / "results.json").read_text())["metrics"]["test/ap@0.5"]
    late, compensated = check["ap@0.5"], ZOO["bev_flow_e2e"]["check"]["ap@0.5"]
    assert 0 < late < no_latency - 0.1 and compensated > late + 0.05
