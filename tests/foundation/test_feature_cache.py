"""The frozen encoder's feature cache: same outputs as encoding, each distinct grid encoded once."""

from __future__ import annotations

import torch
from helpers import compose_config
from torch import nn

from latcoop.core.records import EncoderOutput
from latcoop.model.feature_cache import FeatureCache
from latcoop.run.build import build_datamodule, build_model


class Counting(nn.Module):
    """A deterministic encoder that records how many grids it encodes."""

    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(2, 3, 3, padding=1, stride=2)
        self.rows: list[int] = []

    def forward(self, x):
        self.rows.append(x.shape[0])
        return EncoderOutput(feature=self.conv(x))


def test_cache_returns_the_encoded_features_and_encodes_each_key_once():
    torch.manual_seed(0)
    encoder, cache = Counting().eval(), FeatureCache(max_gib=1.0)
    grids = torch.randn(6, 2, 8, 8)
    keys = torch.tensor([7, 3, 7, 0, 3, 12])
    grids[2], grids[4] = grids[0], grids[1]  # equal keys name equal grids
    with torch.no_grad():
        out = cache.features(encoder, grids, keys, "train")
        torch.testing.assert_close(out, encoder.conv(grids))
        assert encoder.rows == [4]  # the distinct keys 0, 3, 7, 12
        again = cache.features(encoder, grids[[5, 1]], torch.tensor([12, 3]), "train")
        assert encoder.rows == [4]  # all seen: nothing encoded
        torch.testing.assert_close(again, encoder.conv(grids[[5, 1]]))
        cache.features(encoder, grids[:2], keys[:2], "val")  # keys of another split are other grids
        assert encoder.rows == [4, 2]
    assert (cache.hits, cache.misses) == (2, 6)


def test_grids_given_as_a_function_are_gathered_only_for_the_rows_to_encode():
    """A warm cache asks for no grid at all; a cold one only for the first row of each missing key
    (and for every row of a negative key, which is never stored)."""
    torch.manual_seed(0)
    encoder, cache = Counting().eval(), FeatureCache(max_gib=1.0)
    grids = torch.randn(5, 2, 8, 8)
    grids[3] = grids[0]
    keys = torch.tensor([4, 1, -1, 4, 2])
    asked: list[list[int]] = []

    def rows_of(rows):
        asked.append(rows.tolist())
        return grids[rows]

    with torch.no_grad():
        torch.testing.assert_close(cache.features(encoder, rows_of, keys, "train"), encoder.conv(grids))
        assert sorted(sum(asked, [])) == [0, 1, 2, 4]  # row 3 repeats key 4
        asked.clear()
        stored = torch.tensor([0, 1, 4])
        torch.testing.assert_close(cache.features(encoder, rows_of, keys[stored], "train"), encoder.conv(grids[stored]))
        assert asked == []


def test_a_growing_table_keeps_its_rows():
    """Keys beyond the table grow it (its new rows left uninitialised): the rows filled before stay."""
    torch.manual_seed(0)
    encoder, cache = Counting().eval(), FeatureCache(max_gib=1.0)
    grids = torch.randn(3, 2, 8, 8)
    with torch.no_grad():
        cache.features(encoder, grids[:2], torch.tensor([0, 1]), "train")
        cache.features(encoder, grids[2:], torch.tensor([50]), "train")  # far beyond the 2 rows
        assert cache.tables["train"][0].shape[0] >= 51 and encoder.rows == [2, 1]
        torch.testing.assert_close(cache.features(encoder, grids, torch.tensor([0, 1, 50]), "train"), encoder.conv(grids))
    assert encoder.rows == [2, 1]


def test_over_the_memory_limit_the_split_is_encoded_as_usual():
    encoder = Counting().eval()
    cache = FeatureCache(max_gib=3 * 4 * 4 * 4 * 3 / 2**30)  # room for 3 rows of [3, 4, 4] float32
    grids, keys = torch.randn(4, 2, 8, 8), torch.tensor([0, 1, 2, 9])
    with torch.no_grad():
        torch.testing.assert_close(cache.features(encoder, grids, keys, "train"), encoder.conv(grids))
        torch.testing.assert_close(cache.features(encoder, grids, keys, "train"), encoder.conv(grids))
    assert "train" in cache.full and not cache.tables


def test_keys_name_grids_in_the_synthetic_dataset(tmp_path):
    cfg = compose_config(["data=tiny", "channel=uniform", "data.batch_size=8"], tmp_path)
    batch = next(iter(build_datamodule(cfg).train_dataloader()))
    grids = torch.cat([batch.history_bev.flatten(0, 2), batch.current_bev.flatten(0, 1)])
    keys = torch.cat([batch.history_key.flatten(), batch.current_key.flatten()])
    same = keys[:, None] == keys[None, :]
    equal = (grids.flatten(1)[:, None] == grids.flatten(1)[None, :]).all(-1)
    assert same.sum() > len(keys)  # frames are shared between samples and between history and now
    assert equal[same].all()  # one key, one grid


def test_two_stage_forward_is_unchanged_by_the_cache(tmp_path):
    """A frozen encoder through the cache gives the same losses, and a second pass over the same
    batch encodes only the ego frames."""
    overrides = ["data=tiny", "fuser=disconet", "compensator=syncnet", "channel=uniform", "model.freeze=[encoder]"]
    cfg = compose_config(overrides, tmp_path)
    batch = next(iter(build_datamodule(cfg).train_dataloader()))
    torch.manual_seed(0)
    cached = build_model(cfg)
    torch.manual_seed(0)
    plain = build_model(compose_config([*overrides, "model.feature_cache_gib=0"], tmp_path))
    passes: list[list[int]] = []
    cached.encoder.register_forward_hook(lambda _m, args, _out: passes[-1].append(args[0].shape[0]))
    for _ in range(2):
        passes.append([])
        with_cache, without = cached._losses(batch, cached(batch)), plain._losses(batch, plain(batch))
        assert with_cache.keys() == without.keys()
        for name in without:
            torch.testing.assert_close(with_cache[name], without[name])
    assert sum(passes[0]) > batch.batch_size  # the received and current frames, once each
    assert passes[1] == [batch.batch_size]  # only the ego frames (the head needs their skips)



def test_stage_two_without_a_detection_loss_skips_the_head(tmp_path):
    overrides = ["data=tiny", "fuser=disconet", "compensator=syncnet", "channel=uniform",
                 "model.freeze=[encoder,fuser,head]", "model.detection_weight=0"]
    model = build_model(compose_config(overrides, tmp_path)).train()
    batch = next(iter(build_datamodule(compose_config(overrides, tmp_path)).train_dataloader()))
    calls = []
    model.head.register_forward_hook(lambda *_: calls.append(1))
    losses = model._losses(batch, model(batch))
    assert not calls and "det_cls" not in losses and losses["loss"] > 0
    losses["loss"].backward()
    assert any(p.grad is not None for p in model.compensator.parameters())
    model.eval()
    with torch.no_grad():
        model.detect(batch)  # evaluation still detects
    assert calls
