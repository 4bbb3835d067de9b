"""Config dataclasses from YAML/CLI mappings, with the same loud checks everywhere (presets,
``--set`` overrides, simulator and reward sections, node parameters)."""

from __future__ import annotations

import math
import types
import typing
from dataclasses import fields
from typing import Any, TypeVar

T = TypeVar("T")


def _coerce(value: Any, hint: Any, name: str) -> Any:
    """Convert a YAML/CLI value to the annotated type (YAML reads ``1e-4`` as a string); numbers must be
    finite."""
    options = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else ()
    if options:
        if value is None and type(None) in options:
            return None
        hint = next(option for option in options if option is not type(None))
    try:
        if hint is bool:
            if isinstance(value, bool):
                return value
            raise TypeError
        if hint in (int, float):
            if isinstance(value, bool):
                raise TypeError
            if hint is int and isinstance(value, int):  # as given: a float would round above 2**53
                return value
            number = float(value)
            if not math.isfinite(number):  # a nan or inf poisons every value computed from it
                raise ValueError
            converted = int(number) if hint is int else number
            if hint is int and number != converted:
                raise TypeError
            return converted
        if hint is str:
            if not isinstance(value, str):
                raise TypeError
            return value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {getattr(hint, '__name__', hint)}, not {value!r}") from None
    return value


def dataclass_from_dict(cls: type[T], values: dict[str, Any] | None, section: str) -> T:
    """Build a config dataclass from a mapping: unknown keys and badly typed values fail loudly."""
    values = dict(values or {})
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown {section} option(s): {', '.join(unknown)}")
    hints = typing.get_type_hints(cls)
    return cls(**{key: _coerce(value, hints[key], f"{section}.{key}") for key, value in values.items()})
