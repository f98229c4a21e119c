"""The assertion helpers of exercise test cells: their messages must teach."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.grading.checks import (
    check_close,
    check_probabilities,
    check_shape,
    check_true,
    check_type,
)


def test_close_passes_within_tolerance() -> None:
    check_close(1.0 + 1e-9, 1.0, what="x")
    check_close([1.0, 2.0], np.array([1.0, 2.0]), what="x")


def test_close_message_says_what_expected_got_and_hint() -> None:
    with pytest.raises(AssertionError) as err:
        check_close(3.0, 2.71, what="discounted_return([1, 1, 1], 0.9)", hint="discount by gamma")
    text = str(err.value)
    assert "discounted_return([1, 1, 1], 0.9): expected 2.71, got 3." in text
    assert "Hint: discount by gamma" in text


def test_close_reports_none_shape_and_first_mismatch() -> None:
    with pytest.raises(AssertionError, match="forget to `return`"):
        check_close(None, 1.0, what="f()")
    with pytest.raises(AssertionError, match=r"expected shape \(2,\), got shape \(3,\)"):
        check_close([1, 2, 3], [1, 2], what="f()")
    with pytest.raises(AssertionError, match=r"first mismatch at index \(1,\)"):
        check_close([1, 5], [1, 2], what="f()")
    with pytest.raises(AssertionError, match="got str"):
        check_close("abc", 1.0, what="f()")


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
