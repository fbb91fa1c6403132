"""Typed checks for option values where they enter (env kwargs, agent options, CLI values).

Each returns the value as the plain Python type or raises :class:`ConfigError` naming the option
and the value: ``resolution="88"`` or ``shuffle="no"`` are errors, never silently coerced.
"""

from __future__ import annotations

import math
import numbers

from roomenv.errors import ConfigError


def _range_text(lo, hi) -> str:
    if lo is not None and hi is not None:
        return f"within [{lo}, {hi}]"
    return f">= {lo}" if lo is not None else f"<= {hi}"


def integer(name: str, value, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    value = int(value)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(f"{name} must be an integer {_range_text(lo, hi)}, got {value}")
    return value


def number(name: str, value, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError(f"{name} must be {_range_text(lo, hi)}, got {value:g}")
    return value


def boolean(name: str, value) -> bool:
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise ConfigError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")
    return bool(value)


def choice(name: str, value, choices) -> str:
    if value not in tuple(choices):
        raise ConfigError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def resolution(value, lo: int = 8, hi: int = 4096) -> tuple[int, int]:
    """An int (square images) or a (width, height) pair of ints."""
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return (integer("resolution width", value[0], lo, hi), integer("resolution height", value[1], lo, hi))
    if isinstance(value, (list, tuple)) or isinstance(value, (str, bytes)) or not isinstance(value, numbers.Integral) \
            or isinstance(value, bool):
        raise ConfigError(f"resolution must be an int or (width, height) of ints, got {value!r}")
    side = integer("resolution", value, lo, hi)
    return side, side
