"""User-facing errors: one clear paragraph, no traceback (the CLI prints them and exits 2)."""

import math
from numbers import Real


class LatcoopError(Exception):
    """A mistake the user can fix (bad config, missing file); the message says what and how."""


class ConfigError(LatcoopError):
    """A config value or combination that cannot work."""


class DataError(LatcoopError):
    """Missing, corrupt or mismatched data files."""


def is_number(value: object) -> bool:
    """Whether a config value is a finite real number (true/false are not numbers here), the test
    every numeric key's one-line error starts from."""
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)
