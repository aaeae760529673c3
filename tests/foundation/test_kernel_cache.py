"""``import latcoop`` gives oneDNN room for the roll-out's kernel shapes, unless the user chose a size."""

from __future__ import annotations

import os
import subprocess
import sys


def _capacity_after_import(env: dict) -> str:
    code = "import os, latcoop; print(os.environ['ONEDNN_PRIMITIVE_CACHE_CAPACITY'])"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return done.stdout.strip()


def test_latcoop_sets_the_kernel_cache_size_and_a_users_own_wins():
    env = {k: v for k, v in os.environ.items() if k != "ONEDNN_PRIMITIVE_CACHE_CAPACITY"}
    assert _capacity_after_import(env) == "8192"
    assert _capacity_after_import({**env, "ONEDNN_PRIMITIVE_CACHE_CAPACITY": "77"}) == "77"
