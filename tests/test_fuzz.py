"""Property-based tests: mutated shipped YAML files are accepted or reported, never crash.

Every shipped hierarchy, map and car preset is mutated by hypothesis — keys
deleted or misspelt, values replaced by values of the wrong type, unknown
names, huge numbers, NaN, truncated files, binary junk, deep nesting and
alias bombs — and handed to the loader that reads it in real use. The loader
must either accept the file or raise an :class:`~hrlkit.errors.HrlkitError`
whose every line is ``FILE[:LINE[:COL]]: error: ...``; any other exception,
a multi-second stall or a traceback fails the test.

The default run is bounded (a fixed number of derandomized examples when
``CI`` is set, a per-example deadline); ``pytest -m slow`` runs many more.
"""

from __future__ import annotations

import os
import re
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import HIERARCHIES
from hrlkit.errors import HrlkitError
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.car.presets import load_preset
from hrlkit.plugins.city.citymap import load_map
from hrlkit.registry import get_registry

SHIPPED = (
    [("hierarchy", p) for p in sorted(HIERARCHIES.glob("*.yaml"))]
    + [("map", p) for p in sorted((HIERARCHIES / "maps").glob("*.yaml"))]
    + [("car", p) for p in sorted((HIERARCHIES / "cars").glob("*.yaml"))]
)
#: Hierarchies whose clean build takes seconds (vancouver.yaml: the continuous city and its V_Nav GP):
#: mutated only in the slow run, so the default run stays bounded.
EXPENSIVE = {"vancouver.yaml"}
FAST = [(k, p) for k, p in SHIPPED if p.name not in EXPENSIVE]
#: No mutated file of the default set may take this long to load or be refused (a hang).
TIME_LIMIT = 5.0
LOADERS = {"hierarchy": load_hierarchy, "map": load_map, "car": load_preset}

#: A reported problem: the file (or a --set label), optionally line and column, then "error:".
ERROR_LINE = re.compile(r"^(?P<where>.+?)(?::(?P<line>\d+)(?::(?P<col>\d+))?)?: error: \S")
#: Problems about the file as a whole, which have no line to point at.
FILE_LEVEL = ("not a UTF-8 text file", "not a text file", "file too large", "file not found", "document too large")

# The default run: bounded and, in CI, the same examples every time.
IN_CI = bool(os.environ.get("CI"))
DEFAULT = settings(
    max_examples=int(os.environ.get("HRLKIT_FUZZ_EXAMPLES", 150)),
    deadline=None,
    derandomize=IN_CI,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
THOROUGH = settings(DEFAULT, max_examples=int(os.environ.get("HRLKIT_FUZZ_THOROUGH", 3000)), derandomize=False)


# -- mutations ---------------------------------------------------------------------


def _plain(path: Path):
    return yaml.safe_load(path.read_text())


#: Values of the wrong type, out of range, or absurd.
junk_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([0, -1, 2**63, -(2**63) - 1, 10**400, 1e308, -1e308, 1e-320]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(
        [
            "Pikup",
            "taxy",
            "maxq_qq",
            "nowhere",
            "T",
            "passenger ==",
            "1/0",
            "__import__('os')",
            "maps/missing.yaml",
            "",
            " ",
            "true",
            "~",
            "if_else(",
            "[",
            "{",
        ]
    ),
    st.lists(st.integers(-5, 5), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(-3, 3), max_size=3),
)


def _paths(node, prefix=()):
    """Every (path, container) position in a YAML tree: paths to each dict key and list item."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.extend(_paths(v, prefix + (i,)))
    return out


def _get(node, path):
    for k in path:
        node = node[k]
    return node


@st.composite
def tree_mutation(draw, data):
    """Mutate the parsed document one to three times, then dump it back to YAML text."""
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _get(data, path[:-1]), path[-1]
        op = draw(st.sampled_from(["delete", "replace", "rename", "replace", "misspell", "wrap"]))
        if op == "delete":
            del parent[key]
        elif op == "replace":
            parent[key] = draw(junk_values)
        elif op == "wrap":
            parent[key] = draw(st.sampled_from([[parent[key]], {"name": parent[key]}, {"x": parent[key]}]))
        elif op == "rename" and isinstance(parent, dict):
            new = draw(st.one_of(st.text(max_size=8), st.integers(-3, 3), st.none(), st.booleans()))
            if new not in parent:
                parent[new] = parent.pop(key)
        elif op == "misspell":
            value = parent[key]
            if isinstance(value, str) and value:
                i = draw(st.integers(0, len(value) - 1))
                parent[key] = value[:i] + draw(st.sampled_from(["x", "", "  ", "(", "==", "'"])) + value[i + 1 :]
            elif isinstance(parent, dict) and isinstance(key, str) and key + "z" not in parent:
                parent[key + "z"] = parent.pop(key)
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True).encode("utf-8")


@st.composite
def text_mutation(draw, raw: bytes):
    """Byte-level damage: truncation, junk, lost lines, broken indentation."""
    op = draw(st.sampled_from(["truncate", "junk", "drop_line", "indent", "flip"]))
    if op == "truncate":
        return raw[: draw(st.integers(0, len(raw)))]
    if op == "junk":
        at = draw(st.integers(0, len(raw)))
        return raw[:at] + draw(st.binary(min_size=1, max_size=40)) + raw[at:]
    lines = raw.split(b"\n")
    i = draw(st.integers(0, len(lines) - 1))
    if op == "drop_line":
        del lines[i]
    elif op == "indent":
        lines[i] = draw(st.sampled_from([b" ", b"   ", b"\t", b"- "])) + lines[i]
    else:
        line = lines[i]
        if line:
            j = draw(st.integers(0, len(line) - 1))
            line = (
                line[:j]
                + draw(
                    st.sampled_from(
                        [b":", b"-", b"&a ", b"*a", b"!!python/name:os.system ", b"{", b"'", b"\xff", b"#", b"? "]
                    )
                )
                + line[j + 1 :]
            )
            lines[i] = line
    return b"\n".join(lines)


def _bomb(levels: int) -> str:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, levels):
        prev = f"*a{i - 1}"
        lines.append(f"a{i}: &a{i} [{', '.join([prev] * 10)}]")
    return "\n".join(lines) + "\n"


@st.composite
def structural_attack(draw, raw: bytes):
    """Deep nesting or an alias bomb, in place of one top-level value or prepended to the file."""
    op = draw(st.sampled_from(["deep_list", "deep_map", "bomb", "self_alias"]))
    depth = draw(st.sampled_from([50, 400, 3000, 20000]))
    if op == "deep_list":
        extra = "deep: " + "[" * depth + "]" * depth + "\n"
    elif op == "deep_map":
        extra = "deep: " + "{a: " * depth + "1" + "}" * depth + "\n"
    elif op == "bomb":
        extra = _bomb(draw(st.integers(3, 9)))
    else:
        extra = "loop: &l [*l]\n"
    return extra.encode() + raw if draw(st.booleans()) else raw + b"\n" + extra.encode()


@st.composite
def mutated_file(draw, files=tuple(FAST)):
    kind, path = draw(st.sampled_from(files))
    raw = path.read_bytes()
    how = draw(st.sampled_from(["tree", "tree", "tree", "text", "text", "attack"]))
    if how == "tree":
        body = draw(tree_mutation(_plain(path)))
    elif how == "text":
        body = draw(text_mutation(raw))
    else:
        body = draw(structural_attack(raw))
    return kind, path, body


# -- the property ------------------------------------------------------------------


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder laid out like hierarchies/ (maps/, cars/), so relative map and car paths resolve."""
    root = tmp_path_factory.mktemp("fuzz")
    for sub in ("maps", "cars"):
        (root / sub).mkdir()
    get_registry()  # plugin loading is not what is timed
    return root


def check_load(kind: str, file: Path) -> str | None:
    """Load ``file``; return None if it was accepted, the error text if it was reported.

    Fails (raises AssertionError, or lets a foreign exception through) if the
    loader crashed or reported a problem without saying where.
    """
    try:
        LOADERS[kind](file)
    except HrlkitError as exc:
        text = str(exc)
        lines = text.splitlines()
        assert lines, f"an empty {type(exc).__name__}"
        for line in lines:
            m = ERROR_LINE.match(line)
            assert m, f"not a FILE:LINE:COL: error: line: {line!r}"
            assert "Traceback" not in line
            if m["line"] is None and not m["where"].startswith("--set"):
                assert any(f in line for f in FILE_LEVEL), f"a problem inside the file without a line: {line!r}"
        return text
    return None


def _write(workdir: Path, kind: str, original: Path, body: bytes) -> Path:
    folder = {"hierarchy": workdir, "map": workdir / "maps", "car": workdir / "cars"}[kind]
    file = folder / original.name
    file.write_bytes(body)
    if kind == "hierarchy":
        # Maps and cars the hierarchy names are the shipped ones, unmutated.
        for sub in ("maps", "cars"):
            for f in (HIERARCHIES / sub).glob("*.yaml"):
                target = workdir / sub / f.name
                if not target.exists() or target.read_bytes() != f.read_bytes():
                    target.write_bytes(f.read_bytes())
    return file


@DEFAULT
@given(case=mutated_file())
def test_mutated_yaml_is_accepted_or_reported(workdir, case):
    kind, original, body = case
    file = _write(workdir, kind, original, body)
    t0 = time.perf_counter()
    check_load(kind, file)
    assert time.perf_counter() - t0 < TIME_LIMIT, "the loader stalled"


@pytest.mark.slow
@THOROUGH
@given(case=mutated_file(tuple(SHIPPED)))
def test_mutated_yaml_thorough(workdir, case):
    kind, original, body = case
    file = _write(workdir, kind, original, body)
    t0 = time.perf_counter()
    check_load(kind, file)
    assert time.perf_counter() - t0 < TIME_LIMIT + (30.0 if original.name in EXPENSIVE else 0.0)


def test_expensive_files_exist():
    """The slow-only list names real files (a renamed file would silently leave the fuzz run)."""
    assert EXPENSIVE <= {p.name for _, p in SHIPPED}


@pytest.mark.parametrize("kind,path", FAST, ids=[p.name for _, p in FAST])
def test_shipped_files_load(kind, path):
    assert check_load(kind, path) is None


# -- fixed attacks, each with the message it must give --------------------------------

ATTACKS = {
    "alias bomb": (_bomb(9) + "format_version: 1\n", "document too large"),
    "deep nesting": ("format_version: 1\ntasks: " + "[" * 20000 + "]" * 20000 + "\n", "nesting too deep"),
    "recursive alias": ("format_version: 1\ntasks: &t {Root: *t}\n", "error:"),
    "truncated": ((HIERARCHIES / "taxi5x5.yaml").read_text()[:700], "error:"),
    "python tag": ("format_version: 1\nsimulator: !!python/name:os.system\n", "invalid YAML"),
    "huge integer": (
        (HIERARCHIES / "taxi5x5.yaml").read_text().replace("steps: 60000", "steps: " + "9" * 5000),
        "error:",
    ),
}


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_fixed_attacks_are_reported_quickly(workdir, name):
    text, expected = ATTACKS[name]
    file = _write(workdir, "hierarchy", HIERARCHIES / "taxi5x5.yaml", text.encode())
    t0 = time.perf_counter()
    message = check_load("hierarchy", file)
    assert time.perf_counter() - t0 < 5.0
    assert message is not None and expected in message, message
    assert len(message.splitlines()) <= 20


@pytest.mark.parametrize("name", ["alias bomb", "deep nesting", "truncated"])
def test_cli_validate_reports_attacks_without_traceback(cli, tmp_path, name):
    text, expected = ATTACKS[name]
    file = tmp_path / "attack.yaml"
    file.write_text(text)
    res = cli("validate", str(file), timeout=60)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert res.stderr.startswith(f"{file}:") and expected in res.stderr


def test_cli_validate_reports_binary_junk_map_and_car(cli, tmp_path):
    junk = tmp_path / "junk.yaml"
    junk.write_bytes(b"format_version: 1\nsimulator: taxi\n\xff\xfe\x00tasks: {}")
    res = cli("validate", str(junk))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip() == f"{junk}: error: not a UTF-8 text file (bad byte at offset 34)"
    broken_map = tmp_path / "m.yaml"
    broken_map.write_text((HIERARCHIES / "maps" / "vancouver.yaml").read_text().replace("x: 155", "x: [155]", 1))
    res = cli("map", str(broken_map), "--out", str(tmp_path / "m.png"))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert re.match(rf"{re.escape(str(broken_map))}:\d+:\d+: error: ", res.stderr), res.stderr


# -- expressions ---------------------------------------------------------------------------------------------

_leaf = st.one_of(
    st.sampled_from(["taxi_row", "taxi_col", "passenger", "destination", "taxi_at", "T", "nosuch", "true", "false"]),
    st.integers(-(10**6), 10**6).map(str),
    st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
    st.sampled_from(["1e999", "-1e400", "nan", "inf", "9" * 120, "0.0", "1e308", ".5", "3."]),
)


_tree = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "%", "==", "!=", "<", ">=", "and", "or"]), inner).map(
            " ".join
        ),
        inner.map(lambda e: f"({e})"),
        inner.map(lambda e: f"not {e}"),
        inner.map(lambda e: f"-{e}"),
        st.tuples(st.sampled_from(["abs", "min", "max", "if_else", "stand_node"]), st.lists(inner, max_size=3)).map(
            lambda t: f"{t[0]}({', '.join(t[1])})"
        ),
    ),
    max_leaves=40,
)
#: Deep or long ones built directly (a recursive strategy does not reach 10,000 levels).
_deep = st.tuples(st.sampled_from(["(", "not ", "- ", "abs("]), st.integers(1, 10_000)).map(
    lambda t: (t[0] * t[1]) + "1" + (")" * t[1] if "(" in t[0] else "") + " == 1"
)
_long = st.tuples(st.sampled_from([" + ", " * ", " and ", " or "]), st.integers(1, 5_000)).map(
    lambda t: t[0].join(["taxi_row"] * t[1]) + " == 1"
)
expressions = st.one_of(_tree, _deep, _long, st.text(max_size=40))


@DEFAULT
@given(text=expressions)
def test_any_expression_is_compiled_or_reported_and_never_crashes_when_evaluated(workdir, text):
    from hrlkit.expr import ExprRuntimeError

    body = (
        (HIERARCHIES / "taxi5x5.yaml")
        .read_text()
        .replace(
            "termination: passenger == destination", "termination: " + yaml.safe_dump(text, width=10**9).strip(), 1
        )
    )
    file = workdir / "expr.yaml"
    file.write_text(body)
    t0 = time.perf_counter()
    try:
        h = load_hierarchy(file)
    except HrlkitError as exc:
        for line in str(exc).splitlines():
            assert ERROR_LINE.match(line) and "Traceback" not in line, line
        return
    finally:
        assert time.perf_counter() - t0 < TIME_LIMIT, "the loader stalled"
    # It compiled: evaluated in real states, it gives a value or names the expression that failed.
    node = h.root
    rng = __import__("numpy").random.default_rng(0)
    for _ in range(20):
        s = h.augment(h.simulator.reset(rng))
        try:
            node.terminated(s, ())
        except ExprRuntimeError as exc:
            assert str(exc).startswith("'") and "\n" not in str(exc)
