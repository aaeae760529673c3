"""User-facing errors: one clear paragraph, no traceback (the CLI prints them and exits 2)."""


class LatcoopError(Exception):
    """A mistake the user can fix (bad config, missing file); the message says what and how."""


class ConfigError(LatcoopError):
    """A config value or combination that cannot work."""


class DataError(LatcoopError):
    """Missing, corrupt or mismatched data files."""
