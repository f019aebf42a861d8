"""The one error type for malformed system descriptions, scenarios and campaigns."""


class ConfigError(ValueError):
    """A malformed TOML input; ``str()`` is one line that names the file and the offending key."""
