"""A small, safe expression language for terminations, bindings and features.

Designers write predicates such as ``PassLoc == 0 or PassLoc == PassDest``
or bindings such as ``T: PassLoc``. Expressions are parsed here by a
hand-written recursive-descent parser and compiled into closures; nothing is
ever handed to Python's ``eval``.

Grammar (lowest precedence first)::

    expr    := and ('or' and)*
    and     := not ('and' not)*
    not     := 'not' not | compare
    compare := sum (('=='|'!='|'<'|'<='|'>'|'>=') sum)?
    sum     := product (('+'|'-') product)*
    product := unary (('*'|'/'|'%') unary)*
    unary   := '-' unary | atom
    atom    := NUMBER | 'true' | 'false' | NAME | FUNC '(' expr (',' expr)* ')' | '(' expr ')'

Functions: ``abs(x)``, ``floor(x)`` and ``round(x)`` (integers; halves round
away from zero), ``min(a, b)``, ``max(a, b)``, ``clip(x, lo, hi)`` and
``if_else(c, a, b)`` (a when c holds, else b; only the chosen branch is
evaluated), plus any
function the simulator offers through ``Simulator.functions()``. A NAME is a state variable or a task
parameter; the compiler is told which names exist and where they live.

Limits, so that no expression a person (or a fuzzer) writes can crash the
parser or, later, the run: nesting at most :data:`MAX_DEPTH` levels,
at most :data:`MAX_NODES` operations, number literals of at most
:data:`MAX_LITERAL` characters that a float can hold, a simulator function
called with as many arguments as it takes. Each compiled expression knows
its kind (``bool``, ``num`` or ``any``, :func:`kind_of`) so that a
termination that is a number is refused at validation. Division or modulo
by zero at run time raises :class:`ExprRuntimeError` naming the expression
and the values it saw.
"""

from __future__ import annotations

import inspect
import math
import operator
import re
import weakref
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from .errors import SimulationError, did_you_mean

_TOKEN = re.compile(
    r"\s*(?:(?P<num>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?)|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<op>==|!=|<=|>=|[<>()+\-*/%,]))"
)

_CMP = {"==": operator.eq, "!=": operator.ne, "<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}
_ARITH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv, "%": operator.mod}


def _round(x: float) -> int:
    """The nearest integer, halves away from zero (round(2.5) = 3, round(-2.5) = -3), as in most languages."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


_FUNCS: dict[str, tuple[int, Callable[..., Any] | None]] = {
    "abs": (1, abs),
    "floor": (1, math.floor),
    "round": (1, _round),
    "min": (2, min),
    "max": (2, max),
    "clip": (3, _clip),
    "if_else": (3, None),
}
_KEYWORDS = {"and", "or", "not", "true", "false"}
#: The longest number literal an expression may hold (a float has 17 significant digits).
MAX_LITERAL = 100
#: The deepest nesting (parentheses, unary minus, not, function calls) an expression may have.
MAX_DEPTH = 50
#: The most operations (operators, function calls, names, literals) in one expression.
MAX_NODES = 400


class ExprRuntimeError(SimulationError):
    """An expression could not be evaluated in a state (division by zero, a simulator function's error)."""


class ExprError(ValueError):
    """A syntax or name error; ``column`` is the 0-based offset in the text."""

    def __init__(self, message: str, column: int):
        super().__init__(message)
        self.column = column


@dataclass(frozen=True)
class Slot:
    """Where a name's value lives: ('state', index) or ('param', index); ``kind``: bool, num or any."""

    where: str
    index: int
    kind: str = "any"


Compiled = Callable[[tuple, tuple], Any]


def _tokenize(text: str) -> list[tuple[str, str, int]]:
    tokens: list[tuple[str, str, int]] = []
    pos = 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            col = pos + (len(text[pos:]) - len(text[pos:].lstrip()))
            raise ExprError(f"unexpected character '{text[col]}'", col)
        kind = str(m.lastgroup)
        value = m.group(kind)
        tokens.append((kind, value, m.start(kind)))
        pos = m.end()
    tokens.append(("end", "", len(text)))
    return tokens


class _Parser:
    def __init__(self, text: str, names: Mapping[str, Slot], functions: Mapping | None = None):
        self.text = text
        self.functions = functions or {}
        self.tokens = _tokenize(text)
        if len(self.tokens) > 2 * MAX_NODES:
            raise ExprError(f"expression too long ({len(self.tokens) - 1} tokens; at most {2 * MAX_NODES})", 0)
        self.i = 0
        self.names = names
        self.used: set[str] = set()
        self.state_reads: set[int] = set()  # indices of the state variables read
        self.depth = 0
        self.nodes = 0
        #: The kind of each compiled piece: "bool", "num" or "any".
        self.kinds: dict[Compiled, str] = {}
        #: Python source of each compiled piece, written from the parsed tree (never from the text), and the
        #: helpers it names: the whole expression becomes one generated function (see compile_expr).
        self.code: dict[Compiled, str] = {}
        self.env: dict[str, Any] = {}

    def _node(self, fn: Compiled, kind: str, code: str | None = None) -> Compiled:
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise ExprError(f"expression too long (more than {MAX_NODES} operations)", self.peek()[2])
        self.kinds[fn] = kind
        if code is not None:
            self.code[fn] = code
        return fn

    def _src(self, *fns: Compiled) -> list[str] | None:
        """The source of each piece, or None if one has none."""
        out = [self.code.get(f) for f in fns]
        return None if any(c is None for c in out) else out  # type: ignore[return-value]

    def _bind(self, value: Any) -> str:
        """A name for a helper the generated source calls."""
        name = f"_h{len(self.env)}"
        self.env[name] = value
        return name

    def _enter(self, col: int) -> None:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExprError(f"expression nested too deeply (more than {MAX_DEPTH} levels)", col)

    def kind(self, fn: Compiled) -> str:
        return self.kinds.get(fn, "any")

    def peek(self) -> tuple[str, str, int]:
        return self.tokens[self.i]

    def take(self) -> tuple[str, str, int]:
        tok = self.tokens[self.i]
        self.i += 1
        return tok

    def expect(self, value: str) -> None:
        kind, val, col = self.take()
        if val != value:
            raise ExprError(f"expected '{value}', found {('end of expression' if kind == 'end' else repr(val))}", col)

    def parse(self) -> Compiled:
        if self.peek()[0] == "end":
            raise ExprError("empty expression", 0)
        fn = self.or_()
        kind, val, col = self.peek()
        if kind != "end":
            raise ExprError(f"unexpected '{val}'", col)
        return fn

    def or_(self) -> Compiled:
        return self._chain("or", self.and_, any)

    def and_(self) -> Compiled:
        return self._chain("and", self.not_, all)

    def _chain(self, word: str, operand: Callable[[], Compiled], combine: Callable[[Iterable[Any]], bool]) -> Compiled:
        """operand (word operand)*, short-circuiting like Python's and/or."""
        parts = [operand()]
        while self.peek()[1] == word:
            self.take()
            parts.append(operand())
        if len(parts) == 1:
            return parts[0]
        src = self._src(*parts)
        if len(parts) == 2:
            a, b = parts
            code = None if src is None else f"({src[0]} {word} {src[1]})"
            if word == "or":
                return self._node(lambda s, p: a(s, p) or b(s, p), "bool", code)
            return self._node(lambda s, p: a(s, p) and b(s, p), "bool", code)
        if src is None:
            code = None
        elif word == "or":  # any(): True at the first true operand, else False
            code = "(" + "".join(f"True if {c} else " for c in src) + "False)"
        else:  # all(): False at the first false operand, else True
            code = "(" + "".join(f"False if not {c} else " for c in src) + "True)"
        return self._node(lambda s, p: combine(f(s, p) for f in parts), "bool", code)

    def not_(self) -> Compiled:
        if self.peek()[1] == "not":
            col = self.take()[2]
            self._enter(col)
            inner = self.not_()
            self.depth -= 1
            src = self._src(inner)
            return self._node(lambda s, p: not inner(s, p), "bool", None if src is None else f"(not {src[0]})")
        return self.compare()

    def compare(self) -> Compiled:
        left = self.sum_()
        op = self.peek()[1]
        if op in _CMP and self.peek()[0] == "op":
            self.take()
            right = self.sum_()
            src = self._src(left, right)
            return self._node(
                _binary(_CMP[op], left, right), "bool", None if src is None else f"({src[0]} {op} {src[1]})"
            )
        return left

    def sum_(self) -> Compiled:
        left = self.product()
        while self.peek()[0] == "op" and self.peek()[1] in "+-":
            op = self.take()[1]
            right = self.product()
            src = self._src(left, right)
            left = self._node(
                _binary(_ARITH[op], left, right), "num", None if src is None else f"{src[0]} {op} {src[1]}"
            )
        return left

    def product(self) -> Compiled:
        left = self.unary()
        while self.peek()[0] == "op" and self.peek()[1] in ("*", "/", "%"):
            op = self.take()[1]
            right = self.unary()
            fn = _binary(_ARITH[op], left, right) if op == "*" else self._divide(op, left, right)
            src = self._src(left, right)
            if src is None:
                code = None
            elif op == "*":
                code = f"{src[0]} * {src[1]}"
            else:
                code = f"{self._bind(self._divider(op))}({src[0]}, {src[1]})"
            left = self._node(fn, "num", code)
        return left

    def _divider(self, op: str) -> Callable[[Any, Any], Any]:
        """``/`` or ``%`` on two values, with the expression named when the divisor is 0 (both forms call it)."""
        fn, text = _ARITH[op], self.text

        def divide(a: Any, b: Any) -> Any:
            if b == 0:
                raise ExprRuntimeError(f"'{text}' divides by zero ({a} {op} {b})")
            return fn(a, b)

        return divide

    def _divide(self, op: str, left: Compiled, right: Compiled) -> Compiled:
        """``/`` or ``%`` of two pieces, with the expression named when the divisor is 0."""
        divide = self._divider(op)
        return lambda s, p: divide(left(s, p), right(s, p))

    def unary(self) -> Compiled:
        if self.peek()[1] == "-" and self.peek()[0] == "op":
            col = self.take()[2]
            self._enter(col)
            inner = self.unary()
            self.depth -= 1
            src = self._src(inner)
            return self._node(lambda s, p: -inner(s, p), "num", None if src is None else f"(-{src[0]})")
        return self.atom()

    def atom(self) -> Compiled:
        kind, val, col = self.take()
        if kind == "num":
            if len(val) > MAX_LITERAL:
                raise ExprError(f"number literal of {len(val)} characters (at most {MAX_LITERAL})", col)
            const = float(val) if any(c in val for c in ".eE") else int(val)
            if not math.isfinite(const):
                raise ExprError(f"number {val} is too large for a float", col)
            return self._node(_const(const), "num", f"({const!r})")
        if kind == "op" and val == "(":
            self._enter(col)
            inner = self.or_()
            self.expect(")")
            self.depth -= 1
            if inner in self.code:
                self.code[inner] = f"({self.code[inner]})"
            return inner
        if kind == "name":
            if val in ("true", "false"):
                return self._node(_const(val == "true"), "bool", repr(val == "true"))
            if val in _FUNCS and self.peek()[1] == "(":
                return self.call(val, col)
            if val in self.functions and self.peek()[1] == "(":
                return self.call_simulator(val, col)
            if val in _KEYWORDS:
                raise ExprError(f"unexpected '{val}'", col)
            if self.peek()[1] == "(":
                known = sorted(_FUNCS) + sorted(self.functions)
                raise ExprError(
                    f"unknown function '{val}'{did_you_mean(val, known)}; functions: {', '.join(known)}", col
                )
            slot = self.names.get(val)
            if slot is None:
                raise ExprError(
                    f"unknown name '{val}'{did_you_mean(val, self.names)}; "
                    f"known: {', '.join(sorted(self.names)) or 'none'}",
                    col,
                )
            self.used.add(val)
            index = slot.index
            if slot.where == "state":
                self.state_reads.add(index)
                return self._node(lambda s, p: s[index], slot.kind, f"s[{int(index)}]")
            return self._node(lambda s, p: p[index], slot.kind, f"p[{int(index)}]")
        if kind == "end":
            raise ExprError("expression ends too early", col)
        raise ExprError(f"unexpected '{val}'", col)

    def arguments(self) -> list[Compiled]:
        """'(' expr (',' expr)* ')'"""
        self._enter(self.peek()[2])
        self.expect("(")
        args = [self.or_()]
        while self.peek()[1] == ",":
            self.take()
            args.append(self.or_())
        self.expect(")")
        self.depth -= 1
        return args

    def call(self, name: str, col: int) -> Compiled:
        arity, fn = _FUNCS[name]
        args = self.arguments()
        if len(args) != arity:
            raise ExprError(f"{name}() takes {arity} argument(s), got {len(args)}", col)
        src = self._src(*args)
        if name == "if_else":
            c, a, b = args
            same = self.kind(a) if self.kind(a) == self.kind(b) else "any"
            code = None if src is None else f"(({src[1]}) if ({src[0]}) else ({src[2]}))"
            return self._node(lambda s, p: a(s, p) if c(s, p) else b(s, p), same, code)
        assert fn is not None  # only if_else has no Python function, and it returned above
        f = fn
        code = None if src is None else f"{self._bind(f)}({', '.join(src)})"
        if arity == 1:
            a = args[0]
            return self._node(lambda s, p: f(a(s, p)), "num", code)
        if arity == 3:
            a, b, c = args
            return self._node(lambda s, p: f(a(s, p), b(s, p), c(s, p)), "num", code)
        a, b = args
        return self._node(lambda s, p: f(a(s, p), b(s, p)), "num", code)

    def call_simulator(self, name: str, col: int) -> Compiled:
        """A function the simulator offers (e.g. ``stand_node(PassLoc)``), called as it says it may be."""
        fn = self.functions[name]
        args = self.arguments()
        try:
            inspect.signature(fn).bind(*args)
        except TypeError:
            raise ExprError(f"{name}() does not take {len(args)} argument(s): {name}{_signature(fn)}", col) from None
        except ValueError:  # a builtin without a signature: it will say so when called
            pass
        text = self.text

        def apply(*values: Any) -> Any:
            try:
                return fn(*values)
            except Exception as exc:  # the simulator's function: name it, with what it was given
                raise ExprRuntimeError(
                    f"'{text}': {name}({', '.join(map(repr, values))}) raised {type(exc).__name__}: {exc}"
                ) from None

        def call(s: tuple, p: tuple) -> Any:
            return apply(*[f(s, p) for f in args])

        src = self._src(*args)
        return self._node(call, "any", None if src is None else f"{self._bind(apply)}({', '.join(src)})")


def _signature(fn: Callable[..., Any]) -> str:
    try:
        return str(inspect.signature(fn))
    except (TypeError, ValueError):
        return "(...)"


def _const(value: Any) -> Compiled:
    return lambda s, p: value


def _binary(op: Callable[[Any, Any], Any], left: Compiled, right: Compiled) -> Compiled:
    return lambda s, p: op(left(s, p), right(s, p))


def compile_expr(text: str, names: Mapping[str, Slot], functions: Mapping | None = None) -> tuple[Compiled, set[str]]:
    """Compile ``text``; return the closure ``f(state, params)`` and the names used.

    ``functions`` are extra functions of the simulator ({name: callable}).
    Raises :class:`ExprError` with the column of the problem.
    """
    if isinstance(text, bool):
        value = text
        fn = _const(value)
        _KINDS[fn] = "bool"
        _READS[fn] = frozenset()
        return fn, set()
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise ExprError(f"number {text} is not finite", 0)
        fn = _const(text)
        _KINDS[fn] = "num"
        _READS[fn] = frozenset()
        return fn, set()
    parser = _Parser(str(text), names, functions)
    inner = parser.parse()
    fn = _generated(parser, inner) or _guarded(inner, str(text))
    _KINDS[fn] = parser.kind(inner)
    _READS[fn] = frozenset(parser.state_reads)
    return fn, parser.used


#: The generated function of an expression: its source from the parsed tree, the same guard as _guarded.
_TEMPLATE = """def expression(s, p):
    try:
        return {code}
    except _ExprRuntimeError:
        raise
    except (ArithmeticError, TypeError, ValueError) as exc:
        raise _ExprRuntimeError(f"'{{_text}}' cannot be evaluated: {{type(exc).__name__}}: {{exc}}") from None
"""

#: Set False to compile expressions as trees of closures (the interpreter the generated code is tested against).
GENERATE = True


def _generated(parser: _Parser, inner: Compiled) -> Compiled | None:
    """One Python function for the whole expression, or None (the closures serve) if it cannot be built.

    The source holds only what the parser wrote: operators, ``s[i]`` and
    ``p[i]``, ``repr`` of the parsed numbers and the names of helpers bound
    here; no character of the expression's text reaches it.
    """
    code = parser.code.get(inner)
    if not GENERATE or code is None:
        return None
    allowed = {"type": type, "ArithmeticError": ArithmeticError, "TypeError": TypeError, "ValueError": ValueError}
    env = dict(parser.env, _ExprRuntimeError=ExprRuntimeError, _text=parser.text, __builtins__=allowed)
    try:
        exec(compile(_TEMPLATE.format(code=code), "<hrlkit expression>", "exec"), env)  # noqa: S102
    except (SyntaxError, RecursionError, MemoryError, ValueError):  # nested beyond the compiler: use the closures
        return None
    return env["expression"]


def _guarded(fn: Compiled, text: str) -> Compiled:
    """``fn``, with any arithmetic or type fault it meets in a state named as this expression's."""

    def evaluate(s: tuple, p: tuple) -> Any:
        try:
            return fn(s, p)
        except ExprRuntimeError:
            raise
        except (ArithmeticError, TypeError, ValueError) as exc:  # e.g. text where a number was expected
            raise ExprRuntimeError(f"'{text}' cannot be evaluated: {type(exc).__name__}: {exc}") from None

    return evaluate


#: The kind of every compiled expression (weakly held: a compiled function that is dropped is forgotten).
_KINDS: weakref.WeakKeyDictionary[Compiled, str] = weakref.WeakKeyDictionary()


def kind_of(fn: Compiled) -> str:
    """What a compiled expression gives: "bool" (true/false), "num" (a number) or "any" (not known)."""
    return _KINDS.get(fn, "any")


#: The state indices each compiled function reads (expressions, abstractions, tables; see set_reads).
_READS: weakref.WeakKeyDictionary[Any, frozenset[int]] = weakref.WeakKeyDictionary()


def set_reads(fn: Any, indices: Any) -> Any:
    """Declare that ``fn(s, p)`` reads only these indices of the (augmented) state; returns ``fn``.

    What reads what lets model-based planning prove that two states a task
    cannot tell apart have the same targets. Plugin code that declares
    nothing is taken to read anything.
    """
    _READS[fn] = frozenset(int(i) for i in indices)
    return fn


def carry_reads(fn: Any, *sources: Any) -> Any:
    """Declare that ``fn`` reads what the ``sources`` read together (where all of them are known); returns ``fn``."""
    reads = [reads_of(f) for f in sources]
    if all(r is not None for r in reads):
        set_reads(fn, frozenset().union(*reads))  # type: ignore[arg-type]
    return fn


def reads_of(fn: Any) -> frozenset[int] | None:
    """The state indices ``fn`` reads, or None where that is not known (plugin code)."""
    try:
        return _READS.get(fn)
    except TypeError:  # not weakly referable: nothing declared
        return None
