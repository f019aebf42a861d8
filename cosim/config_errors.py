"""The one error type for malformed system descriptions and scenarios: a one-line message naming the key."""


class ConfigError(ValueError):
    """A malformed TOML input; ``str()`` is one line that names the file and the offending key."""
