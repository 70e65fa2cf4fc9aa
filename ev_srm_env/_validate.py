"""The argument checks every constructor and loader of the package shares, so that a bad value is
refused the same way everywhere, with a message naming the argument or field.

NumPy scalars count as Python numbers (``np.int64(20)``, ``np.float32(1.5)``, ``np.True_``), a
bool is not a number nor a number a bool, and complex values are refused. A wrong type raises
:class:`ArgumentTypeError` (a ``TypeError`` that is also a ``ValueError``, which these checks
raised before); a wrong value raises ``ValueError``.
"""

from __future__ import annotations

import math
import numbers
from typing import cast

import numpy as np

MAX_DURATION_S = 3600.0
"""Longest episode or scenario (s): the env precomputes its schedule (64 bytes a step, 46 MB
for an hour at 5 ms), so durations get an upper bound rather than memory growing unbounded."""
MAX_SPEED = 100.0
"""Largest reference speed a scenario may hold (m/s): far above any vehicle here, low enough
that every reward stays finite."""


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong type (a ``TypeError``; also a ``ValueError`` for callers that
    caught the ``ValueError`` raised before these checks)."""


def _interval(lo, hi, lo_open: bool, hi_open: bool) -> str:
    left = "(" if lo_open else "["
    right = ")" if hi_open else "]"
    return f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def number(name: str, value, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, hi_open: bool = False, integer: bool = False,
           unit: str = "") -> float | int:
    """``value`` as a finite float (an int with ``integer=True``) in the interval from ``lo`` to
    ``hi`` (closed unless ``lo_open``/``hi_open``; ``None``: unbounded); else raises naming
    ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        kind = "an integer" if integer else "a real number"
        raise ArgumentTypeError(f"{name} must be {kind}, got {type(value).__name__} {value!r}")
    if integer and not isinstance(value, numbers.Integral):
        raise ArgumentTypeError(f"{name} must be an integer, got {type(value).__name__} "
                                f"{value!r}")
    x = int(cast(numbers.Integral, value)) if integer else float(value)  # Integral: checked
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if ((lo is not None and (x < lo or (lo_open and x == lo)))
            or (hi is not None and (x > hi or (hi_open and x == hi)))):
        suffix = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be in {_interval(lo, hi, lo_open, hi_open)}{suffix}, got "
                         f"{value!r}")
    return x


def flag(name: str, value) -> bool:
    """``value`` (``True``/``False`` or ``np.True_``/``np.False_``) as a bool; else raises."""
    if not isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(f"{name} must be True or False, got {type(value).__name__} "
                                f"{value!r}")
    return bool(value)


def choice(name: str, value, options) -> str:
    """``value``, one of the strings ``options``; else raises naming them."""
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name} must be one of {sorted(options)}, got {value!r}")
    return value


def numbers_array(name: str, value, *, shape: tuple[int, ...] | None = None,
                  ndim: int | None = None, finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array (of ``shape`` or ``ndim`` if given; finite unless
    ``finite=False``); refuses bool, complex, strings and objects, naming ``name`` and the first
    bad entry."""
    if isinstance(value, (str, bytes)):
        raise ArgumentTypeError(f"{name} must be numbers, got {value!r}")
    raw = np.asarray(value)
    if raw.dtype.kind not in "iuf":
        raise ArgumentTypeError(f"{name} must be real numbers (not bool, complex or objects), "
                                f"got dtype {raw.dtype} from {value!r}")
    a = raw.astype(float)
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if ndim is not None and a.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {a.shape}")
    if finite and not np.isfinite(a).all():
        k = int(np.argmin(np.isfinite(a.ravel())))
        raise ValueError(f"{name} must be finite, got {a.ravel()[k]} at index {k}")
    return a


def pair(name: str, value, unit: str = "") -> tuple[float, float]:
    """``(low, high)``: two finite numbers with low < high; else raises naming ``name``."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 2:
        raise ArgumentTypeError(f"{name} must be a pair (low, high), got {value!r}")
    lo = number(f"{name}[0]", value[0], unit=unit)
    hi = number(f"{name}[1]", value[1], unit=unit)
    if not lo < hi:
        raise ValueError(f"{name} must be (low, high) with low < high, got {value!r}")
    return lo, hi


def names(name: str, value, options) -> tuple[str, ...]:
    """``value``, an iterable of strings from ``options`` (a tuple, list, set or array), as a
    tuple; else raises naming ``name`` (a bare string is refused: it would be read letter by
    letter)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ArgumentTypeError(f"{name} must be a tuple of names from {tuple(options)}, got "
                                f"{value!r}")
    value = [str(v) if isinstance(v, np.str_) else v for v in value]
    unknown = [v for v in value if not isinstance(v, str) or v not in options]
    if unknown:
        raise ValueError(f"unknown {name} {unknown}; use {tuple(options)}")
    return tuple(value)
