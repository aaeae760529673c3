"""Construction-time checks of a detector's four parts: each keeps its contract, and they fit together."""

from __future__ import annotations

from torch import nn

from latcoop.core import contracts
from latcoop.core.contracts import Parts
from latcoop.core.errors import ConfigError


def check_parts(parts: Parts) -> None:
    """Every part keeps its contract (latcoop.core.contracts), the compensator suits the fuser's stage,
    and every reader of the collaboration layer has the encoder's channel count."""
    for group, part in parts._asdict().items():
        contracts.check(group, part)
    check_pairing(parts.compensator, parts.fuser)
    # the parts that read the collaboration-layer feature (those whose contract has `channels`)
    readers = {"compensator": parts.compensator} if parts.compensator.level == "feature" else {}
    if parts.fuser.stage == "feature":
        readers["fuser"] = parts.fuser
    check_channels(parts.encoder, **readers, head=parts.head)


def check_channels(encoder: nn.Module, **parts: nn.Module) -> None:
    """Every part reading the collaboration layer must agree with the encoder's channel count."""
    expected = encoder.channels
    for name, part in parts.items():
        if part.channels != expected:
            raise ConfigError(
                f"{name} {type(part).__name__} expects {part.channels} feature channels but encoder "
                f"{type(encoder).__name__} produces {expected}. Leave {name}.channels at "
                "${encoder.channels} or change encoder.channels."
            )


def check_pairing(compensator: nn.Module, fuser: nn.Module) -> None:
    """Fail at construction when a compensator cannot work with a fuser's fusion stage."""
    stage, level = fuser.stage, compensator.level
    comp_name, fuser_name = type(compensator).__name__, type(fuser).__name__
    if level == "detection" and stage != "output":
        raise ConfigError(
            f"Compensator {comp_name} works on detections, but fuser {fuser_name} fuses at the "
            f"'{stage}' stage. Use it with fuser=late (or choose a feature-level compensator)."
        )
    if level == "feature" and not compensator.passthrough and not fuser.uses_neighbours:
        raise ConfigError(
            f"Fuser {fuser_name} ignores the neighbours, so compensator {comp_name} would train and never be "
            "used. Use compensator=none with it, or a collaborative fuser (disconet, v2vnet, attention, ...)."
        )
    if level == "feature" and stage in ("input", "output") and not compensator.passthrough:
        raise ConfigError(
            f"Compensator {comp_name} estimates features, but fuser {fuser_name} fuses at the "
            f"'{stage}' stage where there are no neighbour features. Use an intermediate fuser "
            "(disconet, v2vnet, attention, max, mean, sum, cat) or compensator=none"
            + (" / compensator=kalman." if stage == "output" else ".")
        )
