"""The expression language's generated functions agree with its interpreter (issue 16, item 2).

An expression compiles to one Python function written from its parsed tree
(``hrlkit.expr.GENERATE``); the tree of closures it replaced stays as the
interpreter. Hypothesis writes random expressions of the whole grammar
(and/or chains of two and more, not, comparisons, + - * / %, unary minus,
parentheses, numbers, true/false, state variables, parameters, the built-in
functions, a simulator function) and random states, zeros included: both
forms give the same value of the same type, or the same one-line error.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrlkit import expr
from hrlkit.expr import ExprRuntimeError, Slot, compile_expr

NAMES = {"a": Slot("state", 0, "num"), "b": Slot("state", 1, "num"), "f": Slot("state", 2, "bool")}
NAMES["t"] = Slot("param", 0, "num")


def _table(k):
    if k < 0:
        raise KeyError(k)
    return (7, 3, 5, 11)[int(k) % 4]


FUNCTIONS = {"node": _table}

leaf = st.one_of(
    st.sampled_from(["a", "b", "t", "f", "true", "false", "0", "1", "2", "0.5", "3.25", "1e3"]),
    st.integers(-20, 20).map(str),
)


def _grow(inner):
    return st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "%"]), inner).map(lambda x: f"{x[0]} {x[1]} {x[2]}"),
        st.tuples(inner, st.sampled_from(["==", "!=", "<", "<=", ">", ">="]), inner).map(
            lambda x: f"({x[0]} {x[1]} {x[2]})"
        ),
        st.lists(inner, min_size=2, max_size=4).map(lambda xs: "(" + " or ".join(xs) + ")"),
        st.lists(inner, min_size=2, max_size=4).map(lambda xs: "(" + " and ".join(xs) + ")"),
        inner.map(lambda x: f"not {x}"),
        inner.map(lambda x: f"-({x})"),
        inner.map(lambda x: f"({x})"),
        st.tuples(st.sampled_from(["abs", "floor", "round"]), inner).map(lambda x: f"{x[0]}({x[1]})"),
        st.tuples(st.sampled_from(["min", "max"]), inner, inner).map(lambda x: f"{x[0]}({x[1]}, {x[2]})"),
        st.tuples(inner, inner, inner).map(lambda x: f"clip({x[0]}, {x[1]}, {x[2]})"),
        st.tuples(inner, inner, inner).map(lambda x: f"if_else({x[0]}, {x[1]}, {x[2]})"),
        inner.map(lambda x: f"node({x})"),
    )


expressions = st.recursive(leaf, _grow, max_leaves=12)
states = st.tuples(st.integers(-3, 3), st.sampled_from([0, 1, -2, 0.5, 2.5]), st.booleans())


def _run(fn, s, p):
    try:
        value = fn(s, p)
    except ExprRuntimeError as exc:
        return ("error", str(exc))
    return ("value", type(value).__name__, value)


def _both(text):
    try:
        generated, _ = compile_expr(text, NAMES, FUNCTIONS)
    except expr.ExprError:
        return None
    saved = expr.GENERATE
    expr.GENERATE = False
    try:
        interpreted, _ = compile_expr(text, NAMES, FUNCTIONS)
    finally:
        expr.GENERATE = saved
    return generated, interpreted


@settings(max_examples=300 if os.environ.get("CI") else 600, deadline=None, derandomize=bool(os.environ.get("CI")))
@given(expressions, st.lists(states, min_size=1, max_size=6), st.sampled_from([0, 1, 2.5, -1]))
def test_generated_functions_agree_with_the_interpreter(text, some_states, t):
    pair = _both(text)
    if pair is None:
        return  # refused at compile time, by both forms alike (one parser)
    generated, interpreted = pair
    assert generated.__name__ == "expression"  # the generated form, not the closures
    for s in some_states:
        assert _run(generated, s, (t,)) == _run(interpreted, s, (t,)), (text, s, t)


@pytest.mark.parametrize(
    "text",
    [
        "a / b",  # divides by zero at b = 0, named
        "node(a - 5)",  # the simulator function raises, named with its argument
        "a < f + 1 and not (b == 0.5 or t % 2 == 1)",
        "if_else(a > 0, a, -a) + clip(b, 0, 1) * min(a, t)",
        " + ".join(["a"] * 150) + " == 0",  # a long flat sum
        "(" * 45 + "a" + ")" * 45 + " > 0",  # deep parentheses
    ],
)
def test_hand_written_cases_agree(text):
    generated, interpreted = _both(text)
    assert generated.__name__ == "expression"
    for s in [(0, 0, False), (1, 0.5, True), (-3, 2.5, False), (2, 1, True)]:
        assert _run(generated, s, (1,)) == _run(interpreted, s, (1,)), (text, s)


def test_the_source_holds_no_character_of_the_text():
    parser = expr._Parser("a + __import__ * 2", {"a": Slot("state", 0), "__import__": Slot("state", 1)})
    code = parser.code[parser.parse()]
    assert code == "s[0] + s[1] * (2)"
