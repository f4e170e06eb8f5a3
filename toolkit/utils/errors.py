"""The one error type for a bad setting."""


class ConfigError(ValueError):
    """A setting out of range or of the wrong kind. Messages name the field as
    `SomeConfig.field` with the bad value; the CLI rewrites that to the flag's name and
    reports it in one line (exit status 2). Other ValueErrors are bugs and keep their
    traceback."""
