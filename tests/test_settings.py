"""Every built-in component declares each of its settings once (STYLE.md: "A setting has one source").

The declaration (a settings dataclass made with ``hrlkit.setting``, from which
the Params derive) is what the validator checks, what docs/reference.md lists
and what the component is built with; the factory repeats none of it.
"""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import hrlkit
from hrlkit.components import KINDS, params_of
from hrlkit.registry import get_registry


def _builtins():
    reg = get_registry()
    return [c for k in KINDS for c in reg.components(k) if c.distribution == "hrlkit"]


def _signature(factory) -> inspect.Signature:
    return inspect.signature(factory.__init__ if inspect.isclass(factory) else factory)


@pytest.mark.parametrize("comp", _builtins(), ids=lambda c: f"{c.kind}:{c.name}")
def test_the_factory_repeats_no_default_of_a_declared_setting(comp):
    declared = {p.name for p in comp.params}
    repeated = [
        name
        for name, arg in _signature(comp.factory).parameters.items()
        if name in declared and arg.default is not inspect.Parameter.empty
    ]
    assert repeated == [], f"{comp.kind} '{comp.name}' gives its own default to {repeated}"


@pytest.mark.parametrize("comp", _builtins(), ids=lambda c: f"{c.kind}:{c.name}")
def test_settings_are_a_documented_dataclass(comp):
    assert comp.settings is not None, f"{comp.kind} '{comp.name}' declares loose Params, not a settings dataclass"
    assert tuple(comp.params) == params_of(comp.settings)
    undocumented = [f.name for f in dataclasses.fields(comp.settings) if not f.metadata.get("hrlkit", {}).get("doc")]
    assert undocumented == [], f"{comp.kind} '{comp.name}': settings without a doc: {undocumented}"


def test_a_setting_knows_its_type_default_and_bounds():
    @dataclasses.dataclass(frozen=True)
    class Example:
        size: int = hrlkit.setting(doc="cells per side", low=2)
        rate: float | None = hrlkit.setting(None, "a rate", low=0.0, high=1.0)
        names: list = hrlkit.setting(["a"], "some names")
        file: str = hrlkit.setting("x.yaml", "a file", type="path")
        mode: str = hrlkit.setting("fast", "how", choices=("fast", "slow"))

    size, rate, names, file, mode = params_of(Example)
    assert (size.type, size.required, size.low) == ("int", True, 2)
    assert (rate.type, rate.default, rate.high) == ("float", None, 1.0)
    assert (names.type, names.default) == ("list", ["a"])
    assert Example(size=3).names is not Example(size=3).names  # a fresh list for each instance
    assert (file.type, mode.choices) == ("path", ("fast", "slow"))
    with pytest.raises(TypeError, match="both settings and params"):
        hrlkit.Component("simulator", "x", object, params=[size], settings=Example)
