"""`latcoop show` on a tiny-world run: frames side by side, feature maps, a GIF, validation pictures,
and one clear line (exit 2) for each bad input."""

from __future__ import annotations

import pytest
import torch
from helpers import TINY_FIT
from PIL import Image

from latcoop.cli.main import main
from latcoop.model.predictions import load_predictions


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("show")
    assert main(["fit", *TINY_FIT, f"hydra.run.dir={root}/fit"]) == 0
    ckpt = root / "fit" / "checkpoints" / "last.ckpt"
    assert main(["fit", *TINY_FIT, "method=disconet_syncnet", "model=two_stage", f"model.init_from={ckpt}",
                 "channel=exponential", f"hydra.run.dir={root}/syncnet"]) == 0
    predict = ["logger=none", "channel=fixed", "trainer.limit_predict_batches=2"]
    assert main(["predict", f"ckpt_path={ckpt}", *predict, "channel.tau=0", f"hydra.run.dir={root}/p0"]) == 0
    assert main(["predict", f"ckpt_path={root}/syncnet/checkpoints/last.ckpt", *predict, "channel.tau=3", f"hydra.run.dir={root}/s3"]) == 0
    return root


def test_predictions_hold_one_record_per_ego_frame(runs):
    stale = load_predictions(runs / "s3")
    assert len(stale.frames) == 8 and [r["index"] for r in stale.frames] == list(range(8))  # 2 batches of 4
    record = stale.frame(3)
    assert set(record) >= {"scene", "t", "ego", "boxes", "scores", "gt_boxes", "tau", "delivered", "links"}
    assert record["tau"][record["delivered"]].eq(3).all() and "disconet+syncnet" in stale.method and stale.channel == "fixed(tau=3, drop=0.0)"
    links = record["links"]
    assert len(links["slot"]) == int(record["delivered"].sum()) and links["stale"].shape[1:] == links["estimate"].shape[1:]
    assert "links" not in load_predictions(runs / "p0").frames[0]  # no compensator: no feature maps


def test_show_draws_frames_features_and_a_gif(runs, capsys):
    out = runs / "pictures"
    assert main(["show", str(runs / "p0"), str(runs / "s3"), "frames=1,2", "features=true", "gif=true", f"out={out}"]) == 0
    written = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[1] for p in written] == ["frame_00001.png", "features_00001_run1.png", "frame_00002.png",
                                                       "features_00002_run1.png", "frames.gif"]
    assert Image.open(out / "frame_00001.png").size == (1040, 600)  # two panels of 5.2 x 6 inches at 100 dpi
    assert Image.open(out / "features_00001_run1.png").format == "PNG"
    gif = Image.open(out / "frames.gif")
    assert gif.format == "GIF" and gif.n_frames == 2 and gif.size == (1040, 600)


def test_worst_frames_are_those_whose_ap_falls_most(runs, capsys, monkeypatch):
    from latcoop.cli import show
    drop = {0: 0.1, 1: 0.9, 2: 0.5}
    monkeypatch.setattr(show, "frame_ap", lambda record, iou: drop.get(record["index"], 0.0) if record.get("_first") else 0.0)
    first, second = load_predictions(runs / "p0"), load_predictions(runs / "s3")
    for record in first.frames:
        record["_first"] = True
    assert show.choose_frames([first, second], {"worst": 2}) == [1, 2]


def test_a_validation_picture_each_epoch(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the pictures go into the run folder, never the working folder
    assert main(["fit", *TINY_FIT, "trainer.max_epochs=2", "callbacks=pictures", f"hydra.run.dir={tmp_path}/run"]) == 0
    assert not (tmp_path / "pictures").exists()
    pictures = sorted((tmp_path / "run" / "pictures").glob("*.png"))
    assert [p.name for p in pictures] == ["val_epoch001.png", "val_epoch002.png"]
    assert Image.open(pictures[0]).size == (540, 594)


@pytest.mark.parametrize("args, says", [
    (["{p0}", "frames=999"], "Frame 999 is not in"),
    (["{p0}", "features=true"], "holds no feature maps"),
    (["{root}/nothing"], "No predictions file at"),
    (["{p0}", "colour=red"], "unknown option 'colour'"),
    (["{p0}", "scene=77"], "scene=77 is not in"),
    (["{p0}", "worst=2"], "pass two runs"),
    (["{p0}", "out=/proc/latcoop-pictures"], "out=/proc/latcoop-pictures cannot be written"),
    ([], "needs a predict run folder"),
])
def test_bad_input_is_one_line(runs, capsys, args, says):
    argv = [a.format(p0=runs / "p0", root=runs) for a in args]
    assert main(["show", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert says in err and len(err.splitlines()) == 1


def test_a_file_that_is_not_predictions_is_refused(tmp_path, capsys):
    torch.save([1, 2, 3], tmp_path / "predictions.pt")
    assert main(["show", str(tmp_path)]) == 2
    assert "is not a latcoop-predictions/1 file" in capsys.readouterr().err


def test_runs_of_different_worlds_or_an_unreadable_config_are_one_line(runs, tmp_path, capsys):
    """Two predict runs of different worlds would put unrelated scenes side by side as one frame;
    a config.yaml that is not YAML (or tagged) would be a traceback."""
    import shutil

    from omegaconf import OmegaConf

    other, broken = tmp_path / "other", tmp_path / "broken"
    shutil.copytree(runs / "p0", other)
    shutil.copytree(runs / "p0", broken)
    cfg = OmegaConf.load(other / "config.yaml")
    cfg.data.seeds.test = int(cfg.data.seeds.test) + 1
    OmegaConf.save(cfg, other / "config.yaml")
    (broken / "config.yaml").write_text("data: !!python/object/apply:os.system ['true']\n  - [\n")
    for argv, says in (([str(runs / "p0"), str(other)], "come from different worlds"), ([str(broken)], "cannot be read")):
        capsys.readouterr()
        assert main(["show", *argv, f"out={tmp_path / 'pictures'}"]) == 2
        err = capsys.readouterr().err.strip()
        assert says in err and len(err.splitlines()) == 1


def test_help_is_the_usage_not_a_run(capsys):
    assert main(["show", "--help"]) == 0
    assert "latcoop show RUN [RUN ...]" in capsys.readouterr().out
