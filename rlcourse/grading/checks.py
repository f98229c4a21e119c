"""Assertions for exercise test cells that teach.

Each check raises :class:`AssertionError` with a message in three parts: what was expected,
what came back, and (when given) advice. A student reads that message in ``rlcourse check``
and in the feedback file, so it is the main way a test cell teaches.

Two rules keep the hints honest:

- A function that returned ``None`` (it forgot ``return``) always gets the one generic hint
  :data:`NONE_HINT`, whatever hint the test gives for a wrong value: the test's own hint is
  about a wrong number and would mislead.
- A hint about one particular mistake is attached to the value that mistake produces
  (``wrong=[(value, hint), ...]`` of :func:`check_close`), so it is shown only when that value
  came back; ``hint`` is the general advice shown otherwise.

The advice line says which of the two it is: a mistake recognised from the value (a
``wrong`` entry, or ``None``) is written ``Likely mistake: ...`` (:data:`MISTAKE_PREFIX`),
general advice ``Hint: ...`` (:data:`HINT_PREFIX`). To a student both read as advice; the
grader's summary counts the first kind per question, so the instructor learns how many students
made each known mistake (:mod:`rlcourse.grading.mistakes`).
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "HINT_PREFIX",
    "MISTAKE_PREFIX",
    "NONE_HINT",
    "check_close",
    "check_probabilities",
    "check_scalar",
    "check_shape",
    "check_true",
    "check_type",
]

NONE_HINT = "the function returned None: did you forget `return`?"
#: Starts the line of a message that names a mistake recognised from the value returned.
MISTAKE_PREFIX = "Likely mistake: "
#: Starts the line of a message that gives the test's general advice.
HINT_PREFIX = "Hint: "

_MISSING = object()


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


def _message(what: str, expected: str, got: str, hint: str, *, mistake: str = "") -> str:
    """The message of a failed check; a recognised ``mistake`` is said instead of ``hint``."""
    lines = [f"{what}: expected {expected}, got {got}."]
    if mistake:
        lines.append(f"{MISTAKE_PREFIX}{mistake}")
    elif hint:
        lines.append(f"{HINT_PREFIX}{hint}")
    return "\n".join(lines)


def _fail_if_none(value: Any, what: str, expected: str) -> None:
    if value is None:
        raise AssertionError(_message(what, expected, "None", "", mistake=NONE_HINT))


def _is_real_scalar(value: Any) -> bool:
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, numbers.Real):
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def check_type(value: Any, types: type | tuple[type, ...], *, what: str, hint: str = "") -> None:
    """Fail unless ``value`` is an instance of ``types``."""
    names = " or ".join(t.__name__ for t in types) if isinstance(types, tuple) else types.__name__
    if value is None and not isinstance(None, types):
        _fail_if_none(value, what, f"a {names}")
    if not isinstance(value, types):
        raise AssertionError(
            _message(what, f"a {names}", f"{type(value).__name__} {_fmt(value)}", hint)
        )


def check_scalar(value: Any, *, what: str, hint: str = "") -> None:
    """Fail unless ``value`` is one real number: a Python or numpy int or float, or a 0-d
    numeric array (all of which ``float(value)`` turns into a float). ``bool`` is refused."""
    _fail_if_none(value, what, "a number")
    if not _is_real_scalar(value):
        shape = f" of shape {np.shape(value)}" if isinstance(value, np.ndarray) else ""
        raise AssertionError(
            _message(
                what,
                "a single number (a float)",
                f"{type(value).__name__}{shape} {_fmt(value)}",
                hint or "return one number, e.g. float(result)",
            )
        )


def check_true(
    condition: bool,
    *,
    what: str,
    expected: str,
    got: str,
    hint: str = "",
    value: Any = _MISSING,
) -> None:
    """Fail unless ``condition`` holds; the message is built from the three texts.

    Pass the student's return value as ``value`` to get the generic ``None`` hint when the
    function returned nothing.
    """
    if value is not _MISSING:
        _fail_if_none(value, what, expected)
    if not condition:
        raise AssertionError(_message(what, expected, got, hint))


def check_shape(value: Any, shape: tuple[int, ...], *, what: str, hint: str = "") -> None:
    """Fail unless ``np.shape(value) == shape``."""
    _fail_if_none(value, what, f"shape {tuple(shape)}")
    got = np.shape(value)
    if tuple(got) != tuple(shape):
        raise AssertionError(_message(what, f"shape {tuple(shape)}", f"shape {tuple(got)}", hint))


def _as_floats(value: Any) -> np.ndarray | None:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None


def _matches(actual: np.ndarray, value: Any, atol: float, rtol: float) -> bool:
    other = _as_floats(value)
    return (
        other is not None
        and other.shape == actual.shape
        and bool(np.allclose(actual, other, atol=atol, rtol=rtol))
    )


def check_close(
    actual: Any,
    expected: Any,
    *,
    what: str,
    hint: str = "",
    wrong: Sequence[tuple[Any, str]] = (),
    atol: float = 1e-6,
    rtol: float = 1e-6,
) -> None:
    """Fail unless ``actual`` equals ``expected`` within ``atol + rtol * |expected|``.

    ``None`` gets the generic :data:`NONE_HINT`; shapes are checked next. A mismatch shows
    the difference and the tolerance (two numbers that print alike still differ), and for
    arrays the first mismatching index and how many entries are off.

    Parameters
    ----------
    wrong : sequence of (value, hint)
        Values that known mistakes produce, each with the hint for that mistake; when
        ``actual`` matches one (within the same tolerance) its hint replaces ``hint``, on a
        line of its own that starts with :data:`MISTAKE_PREFIX`. The first match wins.
    """
    expected_arr = np.asarray(expected, dtype=float)
    _fail_if_none(actual, what, _fmt(expected_arr))
    actual_arr = _as_floats(actual)
    if actual_arr is None:
        raise AssertionError(
            _message(what, _fmt(expected_arr), f"{type(actual).__name__} {actual!r}", hint)
        )
    if actual_arr.shape != expected_arr.shape:
        raise AssertionError(
            _message(
                what,
                f"shape {expected_arr.shape}",
                f"shape {actual_arr.shape}: {_fmt(actual_arr)}",
                hint,
            )
        )
    close = np.isclose(actual_arr, expected_arr, atol=atol, rtol=rtol, equal_nan=False)
    if np.all(close):
        return
    mistake = next((text for value, text in wrong if _matches(actual_arr, value, atol, rtol)), "")
    detail = _fmt(actual_arr)
    if actual_arr.ndim == 0:
        diff = float(actual_arr - expected_arr)
        tol = atol + rtol * abs(float(expected_arr))
        detail += f" (difference {diff:.3g}, tolerance {tol:.3g})"
    else:
        bad = np.argwhere(~close)
        first = tuple(int(i) for i in bad[0])
        diff = float(actual_arr[first] - expected_arr[first])
        tol = atol + rtol * abs(float(expected_arr[first]))
        detail += (
            f" (first mismatch at index {first}: expected {expected_arr[first]:.6g}, "
            f"got {actual_arr[first]:.6g}, difference {diff:.3g}, tolerance {tol:.3g}; "
            f"{len(bad)} of {actual_arr.size} entries differ)"
        )
    raise AssertionError(_message(what, _fmt(expected_arr), detail, hint, mistake=mistake))


def check_probabilities(
    probs: Any, *, what: str, axis: int = -1, hint: str = "", atol: float = 1e-8
) -> None:
    """Fail unless ``probs`` is non-negative and sums to one along ``axis``."""
    _fail_if_none(probs, what, "probabilities")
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
