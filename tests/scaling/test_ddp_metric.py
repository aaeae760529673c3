"""The BEV AP metric under real DDP (2 CPU processes, gloo) equals the single-process metric exactly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import scaling_metric_worker as worker  # noqa: E402

WORKER = Path(worker.__file__)


def run_ddp(tmp_path: Path, sharding: str, world: int = 2) -> dict:
    """Start ``world`` worker processes that sync the metric over gloo; rank 0's computed values."""
    out = tmp_path / f"{sharding}.json"
    init = tmp_path / f"init-{sharding}"
    procs = [
        subprocess.Popen([sys.executable, str(WORKER), str(r), str(world), str(init), str(out), sharding],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for r in range(world)
    ]
    logs = [p.communicate(timeout=120)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), "\n".join(logs)
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def single() -> dict:
    return {sort: worker.compute(sort, list(enumerate(worker.frames()))) for sort in worker.SORTS}


def test_frames_are_a_real_case(single):
    # Not a degenerate 0 or 1: the comparison below would then prove little.
    for values in single.values():
        assert 0.05 < values["ap@0.3"] < 0.95 and values["ap@0.3"] >= values["ap@0.7"]


def test_global_ap_under_ddp_equals_single_process_exactly(tmp_path, single):
    """Lightning's DistributedSampler interleaves samples across ranks; the global ranking is exact."""
    ddp = run_ddp(tmp_path, "interleaved")
    assert ddp["global"] == single["global"]


def test_frame_sorted_ap_under_ddp_equals_single_process_with_block_shards(tmp_path, single):
    ddp = run_ddp(tmp_path, "blocks")
    assert ddp == single


def test_frame_sorted_ap_under_ddp_equals_single_process_with_frame_ids(tmp_path, single):
    """Keyed by their index in the split (as the detector does), frames sort the same however sharded."""
    assert worker.compute("frame", list(enumerate(worker.frames())), with_ids=True) == single["frame"]
    ddp = run_ddp(tmp_path, "interleaved-ids")
    assert ddp == single


def test_frame_sorted_ap_without_ids_depends_on_the_sharding(tmp_path, single):
    # what the frame ids fix: keyed by arrival order, interleaved shards reorder the frames
    assert run_ddp(tmp_path, "interleaved")["frame"] != single["frame"]
