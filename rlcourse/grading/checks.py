"""Assertions for exercise test cells that teach.

Each check raises :class:`AssertionError` with a message in three parts: what was expected,
what came back, and (when given) the likely mistake. A student reads that message in
``rlcourse check`` and in the feedback file, so it is the main way a test cell teaches.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "check_close",
    "check_shape",
    "check_probabilities",
    "check_type",
    "check_true",
]


def _fmt(value: Any, max_items: int = 12) -> str:
    arr = np.asarray(value) if not isinstance(value, str) else value
    if isinstance(arr, np.ndarray) and arr.dtype.kind in "biuf":
        if arr.ndim == 0:
            return f"{arr.item():.6g}"
        if arr.size > max_items:
            flat = np.array2string(arr.ravel()[:max_items], precision=4, separator=", ")
            return f"array of shape {arr.shape} starting {flat[:-1]}, ...]"
        with np.printoptions(precision=4, suppress=True, floatmode="maxprec"):
            return np.array2string(arr, separator=", ")
    return repr(value)


def _message(what: str, expected: str, got: str, hint: str) -> str:
    lines = [f"{what}: expected {expected}, got {got}."]
    if hint:
        lines.append(f"Hint: {hint}")
    return "\n".join(lines)


def check_type(value: Any, types: type | tuple[type, ...], *, what: str, hint: str = "") -> None:
    """Fail unless ``value`` is an instance of ``types``."""
    if not isinstance(value, types):
        names = (
            " or ".join(t.__name__ for t in types) if isinstance(types, tuple) else types.__name__
        )
        raise AssertionError(
            _message(what, f"a {names}", f"{type(value).__name__} {_fmt(value)}", hint)
        )


def check_true(condition: bool, *, what: str, expected: str, got: str, hint: str = "") -> None:
    """Fail unless ``condition`` holds; the message is built from the three texts."""
    if not condition:
        raise AssertionError(_message(what, expected, got, hint))


def check_shape(value: Any, shape: tuple[int, ...], *, what: str, hint: str = "") -> None:
    """Fail unless ``np.shape(value) == shape``."""
    got = np.shape(value)
    if tuple(got) != tuple(shape):
        raise AssertionError(_message(what, f"shape {tuple(shape)}", f"shape {tuple(got)}", hint))


def check_close(
    actual: Any,
    expected: Any,
    *,
    what: str,
    hint: str = "",
    atol: float = 1e-6,
    rtol: float = 1e-6,
) -> None:
    """Fail unless ``actual`` equals ``expected`` within ``atol + rtol * |expected|``.

    Shapes are checked first, and ``None`` (a function that forgot to ``return``) gets its own
    message, since both are common and the plain comparison would hide them.
    """
    if actual is None:
        raise AssertionError(
            _message(
                what,
                _fmt(expected),
                "None",
                hint or "did the function forget to `return` its result?",
            )
        )
    try:
        actual_arr = np.asarray(actual, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(
            _message(what, _fmt(expected), f"{type(actual).__name__} {actual!r}", hint)
        ) from None
    expected_arr = np.asarray(expected, dtype=float)
    if actual_arr.shape != expected_arr.shape:
        raise AssertionError(
            _message(
                what,
                f"shape {expected_arr.shape}",
                f"shape {actual_arr.shape}: {_fmt(actual_arr)}",
                hint,
            )
        )
    if not np.allclose(actual_arr, expected_arr, atol=atol, rtol=rtol, equal_nan=False):
        detail = _fmt(actual_arr)
        if actual_arr.ndim > 0:
            bad = np.argwhere(~np.isclose(actual_arr, expected_arr, atol=atol, rtol=rtol))
            first = tuple(int(i) for i in bad[0])
            detail += (
                f" (first mismatch at index {first}: expected {expected_arr[first]:.6g}, "
                f"got {actual_arr[first]:.6g})"
            )
        raise AssertionError(_message(what, _fmt(expected_arr), detail, hint))


def check_probabilities(
    probs: Any, *, what: str, axis: int = -1, hint: str = "", atol: float = 1e-8
) -> None:
    """Fail unless ``probs`` is non-negative and sums to one along ``axis``."""
    arr = np.asarray(probs, dtype=float)
    if np.any(arr < -atol):
        raise AssertionError(
            _message(what, "probabilities >= 0", f"a negative entry {arr.min():.4g}", hint)
        )
    sums = arr.sum(axis=axis)
    if not np.allclose(sums, 1.0, atol=1e-6):
        raise AssertionError(
            _message(what, f"rows summing to 1 along axis {axis}", f"sums {_fmt(sums)}", hint)
        )
