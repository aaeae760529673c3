"""The component contract: what the detector reads of every part, as ``typing.Protocol``s.

A component is an ``nn.Module`` with these attributes (class or instance attributes) and methods;
docs/plugins.md shows the same table (tests/foundation/test_contracts.py compares the two). Which
protocol a compensator or a fuser follows is chosen by its ``level`` or ``stage``. ``check``
names, in one paragraph, the first attribute a part lacks, when the detector is built.
"""

from __future__ import annotations

from typing import Literal, NamedTuple, Optional, Protocol, Union

from torch import Tensor

from latcoop.core.errors import ConfigError
from latcoop.core.records import AttentionFn, Compensated, Detections, EncoderOutput


class Encoder(Protocol):
    """BEV grid -> the collaboration-layer feature that agents send, and the ego's skips."""

    channels: int  # C of the collaboration-layer feature (every reader of it must agree)

    def forward(self, bev: Tensor) -> EncoderOutput: ...


class FeatureCompensator(Protocol):
    """The neighbours' warped, stale features of every present link -> their estimate at the ego's now."""

    level: Literal["feature"]
    passthrough: bool  # True: returns history[:, -1] unchanged (trains nothing, fits every fuser)
    channels: int  # C it reads, the encoder's

    def forward(
        self, history: Tensor, tau: Tensor, ego: Tensor, attention_fn: Optional[AttentionFn] = None
    ) -> Compensated: ...


class DetectionCompensator(Protocol):
    """The neighbours' boxes of their last k received frames (ego frame) -> boxes at the ego's now."""

    level: Literal["detection"]

    def forward(
        self, boxes: Tensor, scores: Tensor, mask: Tensor, tau: Tensor, dt: float
    ) -> tuple[Tensor, Tensor, Tensor]: ...


class FeatureFuser(Protocol):
    """Intermediate fusion: the ego's and the neighbours' collaboration-layer features -> one map.

    With ``has_attention`` it also has ``attention(ego, candidate) -> logits [E, 1, h, w]``, the
    net a compensator may read (``attention_fn``) and whose output it may estimate.
    """

    stage: Literal["feature"]
    uses_neighbours: bool  # False: the ego alone (``single``); the message size is then 0
    has_attention: bool
    channels: int  # C it reads, the encoder's

    def forward(self, ego: Tensor, neighbours: Tensor, mask: Tensor, attention: Optional[Tensor] = None) -> Tensor: ...


class EarlyFuser(Protocol):
    """Early fusion: the ego's and the neighbours' warped occupancy grids -> one grid to encode."""

    stage: Literal["input"]
    uses_neighbours: bool

    def forward(self, ego_bev: Tensor, neighbour_bev: Tensor, mask: Tensor) -> Tensor: ...


class LateFuser(Protocol):
    """Late fusion: the ego's detections and the neighbours' boxes in the ego frame -> merged detections."""

    stage: Literal["output"]
    uses_neighbours: bool

    def forward(self, ego: Detections, boxes: Tensor, scores: Tensor, mask: Tensor) -> Detections: ...


class Head(Protocol):
    """The (fused) collaboration-layer feature -> raw outputs, their loss, decoded boxes."""

    channels: int  # C it reads, the encoder's

    def forward(self, feature: Tensor, skips: list[Tensor]) -> dict[str, Tensor]: ...

    def loss(self, raw: dict[str, Tensor], gt_boxes: Tensor, gt_mask: Tensor) -> dict[str, Tensor]: ...

    def decode(self, raw: dict[str, Tensor]) -> Detections: ...


Compensator = Union[FeatureCompensator, DetectionCompensator]
Fuser = Union[FeatureFuser, EarlyFuser, LateFuser]
# Which protocol a part follows: by group, then by the value of its selector attribute.
SELECTORS: dict[str, tuple[str, dict[str, type]]] = {
    "compensator": ("level", {"feature": FeatureCompensator, "detection": DetectionCompensator}),
    "fuser": ("stage", {"feature": FeatureFuser, "input": EarlyFuser, "output": LateFuser}),
}
PLAIN: dict[str, type] = {"encoder": Encoder, "head": Head}


class Parts(NamedTuple):
    """The four components of a detector."""

    encoder: Encoder
    compensator: Compensator
    fuser: Fuser
    head: Head


def attributes(protocol: type) -> dict[str, str]:
    """The data attributes a protocol declares, with their annotations (as written)."""
    return dict(protocol.__annotations__)


def methods(protocol: type) -> list[str]:
    """The methods a protocol declares."""
    return [name for name, value in vars(protocol).items() if callable(value) and not name.startswith("_")]


def protocol_of(group: str, part: object) -> type:
    """The protocol ``part`` of ``group`` follows (a compensator's by ``level``, a fuser's by ``stage``)."""
    if group in PLAIN:
        return PLAIN[group]
    selector, protocols = SELECTORS[group]
    _require(group, part, selector, " or ".join(repr(v) for v in protocols), f"every {group}")
    value = getattr(part, selector)
    if value not in protocols:
        raise ConfigError(
            f"{group} {type(part).__name__} has {selector} = {value!r}; it must be "
            f"{' or '.join(repr(v) for v in protocols)} (see latcoop/core/contracts.py and docs/plugins.md)."
        )
    return protocols[value]


def check(group: str, part: object) -> None:
    """ConfigError naming the first attribute or method of its contract that ``part`` lacks."""
    protocol = protocol_of(group, part)
    needed_by = f"the {protocol.__name__} contract"
    for name, annotation in attributes(protocol).items():
        _require(group, part, name, annotation, needed_by)
    for name in methods(protocol):
        _require(group, part, name, "a method", needed_by)
    if protocol is FeatureFuser and part.has_attention:  # type: ignore[attr-defined]
        _require(group, part, "attention", "a method, since has_attention is True", needed_by)


def check_class(group: str, factory: object, names: tuple[str, ...]) -> None:
    """ConfigError unless a registered class itself declares ``names`` (read before it is built)."""
    for name in names:
        _require(group, factory, name, "a class attribute", f"every {group} class")


def _require(group: str, part: object, name: str, what: str, needed_by: str) -> None:
    if hasattr(part, name):
        return
    kind = part if isinstance(part, type) else type(part)
    raise ConfigError(
        f"{group} {kind.__name__} (module {kind.__module__}) has no attribute '{name}' ({what}), which "
        f"{needed_by} needs (latcoop/core/contracts.py). Declare it on the class; docs/plugins.md, section 3, "
        "lists every attribute of the contract and what it means."
    )
