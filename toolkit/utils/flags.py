"""Command-line flags generated from config dataclasses: one home for every default."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Iterable


def add_flags(
    parser: argparse.ArgumentParser,
    config,
    names: Iterable[str],
    choices: dict[str, tuple] | None = None,
    helps: dict[str, str] | None = None,
) -> None:
    """`--field-name` for each field of `config` (an instance, whose values become the
    defaults), typed from the default. A bool field becomes an on/off switch. Range checks
    stay with the config: its ConfigError names the field, and the CLI names the flag."""
    choices, helps = choices or {}, helps or {}
    fields = {f.name for f in dataclasses.fields(config)}
    for name in names:
        if name not in fields:
            raise AttributeError(f"{type(config).__name__} has no field {name!r}")
        value = getattr(config, name)
        flag = "--" + name.replace("_", "-")
        kwargs = {"dest": name, "default": value, "help": helps.get(name)}
        if isinstance(value, bool):
            parser.add_argument(flag, action=argparse.BooleanOptionalAction, **kwargs)
            continue
        if name in choices:
            kwargs["choices"] = choices[name]
        parser.add_argument(flag, type=type(value), **kwargs)


def from_flags(cls, args: argparse.Namespace, names: Iterable[str], **overrides):
    """`cls(**{name: args.name ...}, **overrides)`."""
    return cls(**{name: getattr(args, name) for name in names}, **overrides)
