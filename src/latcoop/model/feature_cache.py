"""Collaboration-layer features of a frozen encoder, cached in memory by agent-frame key.

Stage 2 of the two-stage recipe trains only the compensator: the encoder is frozen, so every
received grid always encodes to the same feature. A grid is named by its key (``CollabBatch.
history_key`` / ``current_key``: one per agent-frame of a split), and one frame is received by many
samples (other egos, other times, other latencies), so after the first visits most of the encoder's
work is a table look-up. The cache lives in the model's process only and is emptied whenever the
encoder is trainable, so it can never serve features of other weights.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Union

import torch
from torch import Tensor, nn

# A batch's grids [E, Z, H, W], or a function of row indices [n] returning those rows' grids [n, Z, H, W]
Grids = Union[Tensor, Callable[[Tensor], Tensor]]


class FeatureCache:
    """Per split, a table [N, C, h, w] of encoded features and which rows are filled.

    Args:
        max_gib: stop adding rows once a split's table would exceed this many GiB (the features
            are then computed as usual); 0 turns the cache off.
    """

    def __init__(self, max_gib: float = 4.0) -> None:
        self.max_bytes = float(max_gib) * 2**30
        self.tables: dict[str, tuple[Tensor, Tensor]] = {}
        self.full: set[str] = set()  # splits whose table would exceed max_gib: not cached
        self.hits = self.misses = 0

    def clear(self) -> None:
        self.tables.clear()
        self.full.clear()

    def features(self, encoder: nn.Module, grids: Grids, keys: Tensor, split: str) -> Tensor:
        """``encoder(grids).feature`` [E, C, h, w] for grids [E, Z, H, W] named by ``keys`` [E];
        only keys never seen before are encoded (each distinct one once). A negative key names a
        grid that is not a stored frame (e.g. a re-rendered target): it is encoded every time.

        ``grids`` may instead be a function of row indices returning those rows' grids, so that a
        batch's raw grids are gathered only for the rows that must be encoded (once the cache is
        warm, hardly any: gathering them all copied a step's worth of raw grids for nothing)."""
        take = grids.__getitem__ if isinstance(grids, Tensor) else grids
        every = torch.arange(len(keys), device=keys.device)
        if len(keys) == 0 or split in self.full:
            return encoder(take(every)).feature
        fresh = keys < 0
        if fresh.any():
            rows = every[fresh]
            encoded = encoder(take(rows)).feature
            out = encoded.new_empty(len(keys), *encoded.shape[1:])
            out[rows] = encoded
            if not fresh.all():
                stored = every[~fresh]
                out[stored] = self.features(encoder, lambda r: take(stored[r]), keys[stored], split)
            return out
        unique, inverse = torch.unique(keys, return_inverse=True)
        table, filled = self.tables.get(split, (None, None))
        if table is not None and table.device != keys.device:
            table = None
        size = int(unique.max()) + 1
        missing = unique if table is None else unique[~_filled(filled, unique)]
        self.hits += len(unique) - len(missing)
        self.misses += len(missing)
        if len(missing):
            # the first row of each missing key
            first = torch.full((size,), len(keys), dtype=torch.long, device=keys.device)
            first = first.scatter_reduce(0, keys, every, "amin")
            encoded = encoder(take(first[missing])).feature
            table, filled = self._grow(split, table, filled, size, encoded)
            if table is None:  # over the memory limit: no caching for this split
                return encoder(take(every)).feature
            table[missing] = encoded.detach()
            filled[missing] = True
        return table[unique][inverse]

    def _grow(self, split: str, table, filled, size: int, encoded: Tensor):
        rows = 0 if table is None else table.shape[0]
        if size > rows:
            most = int(self.max_bytes // (encoded[0].numel() * encoded.element_size()))
            if size > most:
                self.tables.pop(split, None)
                self.full.add(split)
                return None, None
            # shuffled keys reach nearly the largest one in the first batch, so growing by a quarter
            # keeps both the copies and the unused rows few
            rows = min(max(size, rows + rows // 4), most)
            # uninitialised: only filled rows are ever read, and the pages of rows never filled are
            # never touched, so they cost no memory (a split's table is ~1.6 GB once every frame is in)
            grown = encoded.new_empty(rows, *encoded.shape[1:])
            grown_filled = torch.zeros(rows, dtype=torch.bool, device=encoded.device)
            if table is not None:
                kept = filled.nonzero().flatten()
                grown[kept] = table[kept]
                grown_filled[: filled.shape[0]] = filled
            table, filled = grown, grown_filled
            self.tables[split] = (table, filled)
        return table, filled


def _filled(filled: Tensor, keys: Tensor) -> Tensor:
    """Which keys have a filled row (keys beyond the table are not filled)."""
    inside = keys < filled.shape[0]
    return inside & filled[keys.clamp_max(filled.shape[0] - 1)]
