"""The expression language of terminations, bindings and features: safe, exact, located errors."""

from __future__ import annotations

import pytest

from hrlkit.expr import ExprError, Slot, compile_expr

NAMES = {"a": Slot("state", 0), "b": Slot("state", 1), "T": Slot("param", 0)}


def ev(text, s=(3, 4), p=(7,), functions=None):
    fn, _ = compile_expr(text, NAMES, functions)
    return fn(s, p)


@pytest.mark.parametrize(
    "text,value",
    [
        ("a + b * 2", 11),
        ("(a + b) * 2", 14),
        ("-a + T", 4),
        ("T % 4", 3),
        ("a / 2", 1.5),
        ("a == 3 and b == 4", True),
        ("a == 3 and not b == 4", False),
        ("a > 5 or T >= 7", True),
        ("not a == 3 or b < 0", False),
        ("abs(a - b)", 1),
        ("min(a, b) + max(a, T)", 10),
        ("if_else(a < b, 10, 20)", 10),
        ("if_else(a > b, 10, 20)", 20),
        ("true", True),
        ("2.5e1", 25.0),
        ("floor(a / 2)", 1),
        ("floor(-a / 2)", -2),
        ("round(a / 2)", 2),  # halves away from zero, not to even
        ("round(-a / 2)", -2),
        ("round(b / 3)", 1),
        ("clip(T, a, b)", 4),
        ("clip(a - T, 0, 10)", 0),
    ],
)
def test_values_and_precedence(text, value):
    assert ev(text) == value


def test_if_else_evaluates_only_the_chosen_branch():
    assert ev("if_else(b == 0, a / b, 1)") == 1  # a / b would divide by zero


def test_simulator_functions():
    assert ev("twice(T) + a", functions={"twice": lambda x: 2 * x}) == 17


@pytest.mark.parametrize(
    "text,column,message",
    [
        ("a == == b", 5, "unexpected '=='"),
        ("a + c", 4, "unknown name 'c'"),
        ("abs(a, b)", 0, "abs() takes 1 argument(s), got 2"),
        ("(a + b", 6, "expected ')'"),
        ("a $ b", 2, "unexpected character '$'"),
        ("", 0, "empty expression"),
        ("a + flor(b)", 4, "unknown function 'flor' (did you mean 'floor'?); functions: abs, clip, floor, if_else"),
        ("clip(a, b)", 0, "clip() takes 3 argument(s), got 2"),
    ],
)
def test_errors_carry_their_column(text, column, message):
    with pytest.raises(ExprError) as info:
        compile_expr(text, NAMES)
    assert info.value.column == column and message in str(info.value)


def test_names_used_are_reported():
    _, used = compile_expr("a + T > 1", NAMES)
    assert used == {"a", "T"}


def test_python_is_never_evaluated():
    for text in ("__import__('os')", "a.__class__", "[a]", "lambda: 1"):
        with pytest.raises(ExprError):
            compile_expr(text, NAMES)
