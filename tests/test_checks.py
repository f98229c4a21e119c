"""The assertion helpers of exercise test cells: their messages must teach."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.grading.checks import (
    HINT_PREFIX,
    MISTAKE_PREFIX,
    NONE_HINT,
    check_close,
    check_probabilities,
    check_scalar,
    check_shape,
    check_true,
    check_type,
)


def _message(check, *args, **kwargs) -> str:
    with pytest.raises(AssertionError) as err:
        check(*args, **kwargs)
    return str(err.value)


def test_close_passes_within_tolerance() -> None:
    check_close(1.0 + 1e-9, 1.0, what="x")
    check_close([1.0, 2.0], np.array([1.0, 2.0]), what="x")
    check_close(np.float32(0.5), 0.5, what="x")
    check_close(np.array(2.5), 2.5, what="a 0-d array")


def test_close_message_says_what_expected_got_and_hint() -> None:
    text = _message(
        check_close, 3.0, 2.71, what="discounted_return([1, 1, 1], 0.9)", hint="discount by gamma"
    )
    assert "discounted_return([1, 1, 1], 0.9): expected 2.71, got 3 " in text
    assert "Hint: discount by gamma" in text


def test_a_value_that_prints_alike_shows_difference_and_tolerance() -> None:
    text = _message(check_close, 1.4921801, 1.49218, what="G", atol=1e-8, rtol=0)
    assert "expected 1.49218, got 1.49218 (difference 1e-07, tolerance 1e-08)" in text
    text = _message(check_close, [1.0, 2.0000005], [1.0, 2.0], what="V", atol=1e-7, rtol=0)
    assert "difference 5e-07, tolerance 1e-07; 1 of 2 entries differ" in text


def test_none_gets_the_generic_hint_before_the_tests_own() -> None:
    for check, args in [
        (check_close, (None, 1.0)),
        (check_shape, (None, (3,))),
        (check_probabilities, (None,)),
        (check_scalar, (None,)),
        (check_type, (None, float)),
    ]:
        text = _message(check, *args, what="f()", hint="trace decay: gamma * lambda")
        assert NONE_HINT in text and "trace decay" not in text, check.__name__
        # A missing `return` is a mistake recognised from the value, like a `wrong` entry.
        assert text.endswith(f"\n{MISTAKE_PREFIX}{NONE_HINT}"), check.__name__
    text = _message(
        check_true, False, what="f()", expected="2", got="None", hint="the max", value=None
    )
    assert NONE_HINT in text and "the max" not in text


def test_a_specific_hint_is_shown_only_for_the_value_of_its_mistake() -> None:
    wrong = [(1.25, "R_3 is discounted by gamma**2, not gamma**3")]
    text = _message(check_close, 1.25, 2.5, what="G", hint="general", wrong=wrong)
    assert "gamma**3" in text and "general" not in text
    text = _message(check_close, 3.5, 2.5, what="G", hint="general", wrong=wrong)
    assert "general" in text and "gamma**3" not in text
    # A wrong value of another shape never matches.
    text = _message(check_close, [1.0, 2.0], [0.0, 0.0], what="V", hint="g", wrong=[(1.0, "x")])
    assert "Hint: g" in text


def test_a_named_mistake_and_general_advice_are_told_apart_by_their_line() -> None:
    """The grader's summary counts named mistakes by the line's first words; a student
    reads either line as advice."""
    wrong = [(1.25, "R_3 is discounted by gamma**2"), (1.25, "shadowed: the first wins")]
    named = _message(check_close, 1.25, 2.5, what="G", hint="general", wrong=wrong)
    assert named.splitlines()[1:] == [f"{MISTAKE_PREFIX}R_3 is discounted by gamma**2"]
    general = _message(check_close, 3.5, 2.5, what="G", hint="general", wrong=wrong)
    assert general.splitlines()[1:] == [f"{HINT_PREFIX}general"]
    assert MISTAKE_PREFIX not in general and HINT_PREFIX not in named
    # No advice at all: the message is the one line of what was expected and what came back.
    assert len(_message(check_close, 3.5, 2.5, what="G").splitlines()) == 1


def test_close_reports_shape_and_first_mismatch() -> None:
    with pytest.raises(AssertionError, match=r"expected shape \(2,\), got shape \(3,\)"):
        check_close([1, 2, 3], [1, 2], what="f()")
    with pytest.raises(AssertionError, match=r"first mismatch at index \(1,\)"):
        check_close([1, 5], [1, 2], what="f()")
    with pytest.raises(AssertionError, match="got str"):
        check_close("abc", 1.0, what="f()")


def test_scalar_accepts_any_real_number_and_refuses_the_rest() -> None:
    for value in (1.0, 2, np.float64(0.5), np.float32(0.5), np.int64(3), np.array(1.5)):
        check_scalar(value, what="G")
    for value in (np.array([1.0]), [1.0], "1.0", True, 1j):
        with pytest.raises(AssertionError, match="expected a single number"):
            check_scalar(value, what="G")


def test_shape_probabilities_type_true() -> None:
    check_shape(np.zeros((2, 3)), (2, 3), what="P")
    with pytest.raises(AssertionError, match=r"expected shape \(3, 2\), got shape \(2, 3\)"):
        check_shape(np.zeros((2, 3)), (3, 2), what="P")
    check_probabilities([[0.5, 0.5], [1.0, 0.0]], what="pi")
    with pytest.raises(AssertionError, match="sums"):
        check_probabilities([[0.5, 0.6]], what="pi")
    with pytest.raises(AssertionError, match="negative"):
        check_probabilities([[1.5, -0.5]], what="pi")
    check_type(1.0, float, what="G")
    with pytest.raises(AssertionError, match="expected a float"):
        check_type(1, float, what="G")
    with pytest.raises(AssertionError, match="expected 3 steps, got 4"):
        check_true(False, what="episode", expected="3 steps", got="4")
    check_true(True, what="episode", expected="3 steps", got="3", value=3)
