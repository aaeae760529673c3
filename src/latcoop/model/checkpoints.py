"""Reading checkpoints with clear errors, and the config stored inside them."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any, Optional

import torch

from latcoop.core.errors import DataError
from latcoop.model.zoo import resolve

# Where a checkpoint keeps the overrides of the `latcoop fit` command line that wrote it
# (latcoop.run.callbacks.command_line.StoreOverrides); evaluating it recomposes them.
OVERRIDES_KEY = "latcoop_overrides"


def load_checkpoint(path: str | Path, key: str = "ckpt_path") -> dict[str, Any]:
    """Load a Lightning checkpoint on the CPU (tensors and plain data only); a missing, unreadable
    or unsafe file is a DataError. ``key``: the config key that named the file, for the message."""
    path = resolve(path).expanduser()  # zoo:<name> is a shipped checkpoint
    if not path.is_file():
        raise DataError(f"Checkpoint not found: {path}. Pass {key}=<run folder>/checkpoints/last.ckpt of a finished run.")
    try:
        # weights_only: only tensors and plain data are unpickled, so a crafted file cannot run code
        # (latcoop's own checkpoints hold nothing else)
        checkpoint = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        if "Unsupported global" not in str(err):  # garbage that starts like a pickle, not a refused object
            raise DataError(f"Checkpoint {path} cannot be read (not a valid pickle); it is corrupt or not a checkpoint.") from err
        raise DataError(
            f"Checkpoint {path} was refused: it holds Python objects beyond tensors and plain data, and "
            "loading it could run code. latcoop's checkpoints never do; if you trust its source, load it "
            "yourself (torch.load(..., weights_only=False)) and save its state_dict with plain data only."
        ) from err
    except Exception as err:
        raise DataError(f"Checkpoint {path} cannot be read ({type(err).__name__}: {err}); it is corrupt or not a checkpoint.") from err
    if not isinstance(checkpoint, dict) or "state_dict" not in checkpoint:
        raise DataError(f"{path} is not a Lightning checkpoint (no 'state_dict'); was it written by `latcoop fit`?")
    return checkpoint


# Keys older checkpoints store that latcoop no longer has: model.oracle (evaluation only, it was
# never trained with; the oracles live in research/oracles now).
RETIRED = {"model": ("oracle",)}


def stored_config(checkpoint: dict[str, Any], path: str | Path) -> dict[str, Any]:
    """The run config saved by CollaborativeDetector inside a checkpoint."""
    config = checkpoint.get("hyper_parameters", {}).get("config")
    if not config:
        raise DataError(f"Checkpoint {path} holds no latcoop config; it was not written by `latcoop fit`.")
    retired = {group: [k for k in keys if k in config.get(group, {})] for group, keys in RETIRED.items()}
    if not any(retired.values()):
        return config
    config = {**config}  # the checkpoint's own dict stays as it was read
    for group, keys in retired.items():
        config[group] = {k: v for k, v in config[group].items() if k not in keys}
    return config


def stored_overrides(checkpoint: dict[str, Any]) -> Optional[list[str]]:
    """The fit command line's overrides inside a checkpoint; None for checkpoints written before
    latcoop stored them."""
    overrides = checkpoint.get(OVERRIDES_KEY)
    return None if overrides is None else [str(o) for o in overrides]


def check_fits(model: torch.nn.Module, theirs: dict[str, torch.Tensor], path: str | Path) -> None:
    """DataError (one paragraph) if a checkpoint's ``state_dict`` (read from ``path``) does not fit
    ``model``: names missing or unexpected, or shapes that differ (another architecture)."""
    ours = model.state_dict()
    missing = sorted(set(ours) - set(theirs))
    unexpected = sorted(set(theirs) - set(ours))
    reshaped = sorted(k for k in set(ours) & set(theirs) if tuple(ours[k].shape) != tuple(theirs[k].shape))
    if not (missing or unexpected or reshaped):
        return
    parts = [
        f"{len(names)} {what} (e.g. {', '.join(names[:2])})"
        for names, what in ((missing, "tensors the model needs are missing"), (unexpected, "tensors are unexpected"), (reshaped, "have another shape"))
        if names
    ]
    raise DataError(
        f"Checkpoint {path} does not fit the model this command builds: {'; '.join(parts)}. It was trained with "
        "other components or sizes; evaluate it without overriding its architecture (its stored config is used), "
        "or train the architecture you named."
    )
