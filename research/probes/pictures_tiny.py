"""How long every kind of picture takes on the tiny world (the pictures' target: under a minute).

    python research/probes/pictures_tiny.py [--work DIR] > research/snapshots/pictures_tiny.txt

Trains a tiny DiscoNet and a SyncNet on it (not timed), then times what draws pictures: two
`latcoop predict` runs of the test split (DiscoNet at tau = 0, SyncNet at tau = 3), one
`latcoop show` of both side by side with feature maps and a GIF (4 worst frames), and a 1-epoch fit
with `callbacks=pictures` less the same fit without it (the validation picture).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import platform
import tempfile
import time
from pathlib import Path

import torch

from latcoop.cli.main import main as latcoop

TINY = ["data=tiny", "logger=none", "test_after_fit=false", "trainer.max_epochs=1"]


def quiet(argv: list[str]) -> int:
    """latcoop's exit code; what it prints (tables, file names) is not this report's."""
    with contextlib.redirect_stdout(io.StringIO()):
        return latcoop(argv)


def timed(argv: list[str]) -> float:
    start = time.perf_counter()
    code = quiet(argv)
    if code:
        raise SystemExit(f"latcoop {' '.join(argv)} failed with exit {code}")
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", default=None, help="a folder for the runs (default: a temporary one)")
    root = Path(parser.parse_args().work or tempfile.mkdtemp(prefix="latcoop-pictures-"))
    quiet(["fit", *TINY, f"hydra.run.dir={root}/fit"])
    ckpt = root / "fit" / "checkpoints" / "last.ckpt"
    quiet(["fit", *TINY, "method=disconet_syncnet", "model=two_stage", f"model.init_from={ckpt}", "channel=exponential",
             f"hydra.run.dir={root}/syncnet"])
    steps = {
        "predict DiscoNet, tau = 0": ["predict", f"ckpt_path={ckpt}", "logger=none", "channel=fixed", "channel.tau=0", f"hydra.run.dir={root}/p0"],
        "predict DiscoNet + SyncNet, tau = 3": ["predict", f"ckpt_path={root}/syncnet/checkpoints/last.ckpt", "logger=none", "channel=fixed",
                                                "channel.tau=3", f"hydra.run.dir={root}/s3"],
        "show both, worst 4 frames, feature maps, GIF": ["show", str(root / "p0"), str(root / "s3"), "worst=4", "features=true", "gif=true",
                                                          f"out={root}/pictures"],
    }
    seconds = {name: timed(argv) for name, argv in steps.items()}
    plain = timed(["fit", *TINY, f"hydra.run.dir={root}/plain"])
    drawn = timed(["fit", *TINY, "callbacks=pictures", f"hydra.run.dir={root}/drawn"])
    seconds["validation picture (fit with callbacks=pictures less without)"] = drawn - plain
    print(f"# latcoop pictures on data=tiny, {time.strftime('%Y-%m-%d')}, {platform.node()} "
          f"({torch.get_num_threads()} threads), `python research/probes/pictures_tiny.py`")
    for name, value in seconds.items():
        print(f"{value:7.1f} s  {name}")
    print(f"{sum(seconds.values()):7.1f} s  all pictures (in one process; each latcoop command started alone adds ~6 s of imports)")


if __name__ == "__main__":
    main()
