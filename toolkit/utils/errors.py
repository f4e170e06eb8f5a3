"""The one error type for a bad setting."""

from math import inf


class ConfigError(ValueError):
    """A setting out of range or of the wrong kind. Messages name the field as
    `SomeConfig.field` with the bad value; the CLI rewrites that to the flag's name and
    reports it in one line (exit status 2). Other ValueErrors are bugs and keep their
    traceback."""


def require_int(config, name: str, minimum: int) -> None:
    """Raise ConfigError unless `config.name` is an int (not a bool) of at least `minimum`."""
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        kind = "a positive" if minimum > 0 else "a non-negative"
        raise ConfigError(f"{type(config).__name__}.{name} must be {kind} integer, got {value!r}")


def require_nonneg(config, name: str) -> None:
    """Raise ConfigError unless `config.name` is a finite number (not a bool) of at least 0."""
    value = getattr(config, name)
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < inf:
        raise ConfigError(f"{type(config).__name__}.{name} must be >= 0, got {value!r}")


def require_range(config, name: str, low: float, high: float, closed: bool = False) -> None:
    """Raise ConfigError unless `config.name` is a number (not a bool) in [low, high), or in
    [low, high] if `closed`."""
    value = getattr(config, name)
    number = not isinstance(value, bool) and isinstance(value, int | float)
    if not (number and low <= value and (value <= high if closed else value < high)):
        end = "]" if closed else ")"
        raise ConfigError(
            f"{type(config).__name__}.{name} must be in [{low:g}, {high:g}{end}, got {value!r}"
        )


def require_choice(config, name: str, choices) -> None:
    """Raise ConfigError unless `config.name` is one of `choices`."""
    value = getattr(config, name)
    if value not in choices:
        raise ConfigError(
            f"{type(config).__name__}.{name} must be one of {', '.join(choices)}, got {value!r}"
        )
