"""The house rules of imports, checked by parsing every module (STYLE.md, "The shape of the house").

1. ``core/`` (``hrlkit``) imports nothing from ``plugins/``: the registry names the
   built-in plugin modules as strings.
2. A world (``plugins/<world>/``) imports another world only through what that
   world's package exports (``from hrlkit.plugins.car import NumpyVehicle``),
   never one of its modules (``hrlkit.plugins.car.vehicle_numpy``).
3. No module under ``plugins/`` uses a private name (``_x``) of another module,
   by import or as an attribute of an imported module. A built-in plugin needs
   only the public API that a third-party plugin has.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Source folders and the package each one is installed as.
PACKAGES = {"core": "hrlkit", "plugins": "hrlkit.plugins"}


def module_name(path: Path, root: Path) -> str:
    """The dotted module name of a source file (``plugins/car/follow.py`` -> ``hrlkit.plugins.car.follow``)."""
    rel = path.relative_to(root)
    parts = [PACKAGES[rel.parts[0]], *rel.parts[1:]]
    parts[-1] = parts[-1][:-3]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _absolute(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute name a (possibly relative) ``from ... import`` refers to."""
    if level == 0:
        return target or ""
    base = module.split(".")
    base = base if is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _world(module: str) -> str | None:
    """The world of a plugins module: ``hrlkit.plugins.car.follow`` -> ``car``."""
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[:2] == ["hrlkit", "plugins"] else None


def violations(root: Path = ROOT) -> list[str]:
    """Every import that breaks the rules above, as 'path:line: what'."""
    out = []
    for folder in PACKAGES:
        for path in sorted((root / folder).rglob("*.py")):
            module = module_name(path, root)
            is_package = path.name == "__init__.py"
            tree = ast.parse(path.read_text(), str(path))
            where = f"{path.relative_to(root)}"
            imported_modules = set()  # local names bound to modules of hrlkit
            for node in ast.walk(tree):
                targets: list[tuple[str, str | None, int]] = []  # (module imported from, name, line)
                if isinstance(node, ast.Import):
                    for alias in node.names:
                        targets.append((alias.name, None, node.lineno))
                        if alias.name.startswith("hrlkit"):
                            imported_modules.add(alias.asname or alias.name.split(".")[0])
                elif isinstance(node, ast.ImportFrom):
                    source = _absolute(module, is_package, node.level, node.module)
                    for alias in node.names:
                        targets.append((source, alias.name, node.lineno))
                        if source.startswith("hrlkit"):
                            imported_modules.add(alias.asname or alias.name)
                for source, name, line in targets:
                    full = f"{source}.{name}" if name else source
                    if folder == "core" and (source.startswith("hrlkit.plugins") or full.startswith("hrlkit.plugins")):
                        out.append(f"{where}:{line}: core imports a plugin ({full})")
                    if folder != "plugins" or not source.startswith("hrlkit"):
                        continue
                    if name is not None and _private(name) and source != module:
                        out.append(f"{where}:{line}: imports the private name '{name}' of {source}")
                    own, other = _world(module), _world(full)
                    if other is not None and other != own:
                        depth = len(source.split("."))
                        # Allowed: `import hrlkit.plugins.car`, `from hrlkit.plugins.car import X`,
                        # `from hrlkit.plugins import car`.
                        if depth > 3 or (name is None and len(full.split(".")) > 3):
                            out.append(
                                f"{where}:{line}: world '{own}' imports {source} (a module inside world "
                                f"'{other}'); import what hrlkit.plugins.{other} exports"
                            )
            if folder != "plugins":
                continue
            for node in ast.walk(tree):
                if (
                    isinstance(node, ast.Attribute)
                    and _private(node.attr)
                    and isinstance(node.value, ast.Name)
                    and node.value.id in imported_modules
                ):
                    out.append(f"{where}:{node.lineno}: uses the private name '{node.value.id}.{node.attr}'")
    return out


def test_the_source_tree_keeps_the_import_rules():
    assert violations() == []


def test_the_rules_catch_a_private_cross_module_import(tmp_path):
    for folder in PACKAGES:
        (tmp_path / folder).mkdir()
    (tmp_path / "plugins" / "car").mkdir()
    (tmp_path / "plugins" / "city").mkdir()
    (tmp_path / "plugins" / "city" / "drive.py").write_text(
        "from hrlkit.plugins.car.follow import FollowPolicy\n"
        "from hrlkit.plugins.car import _private_law\n"
        "from hrlkit import plotting\n"
        "plotting._plt()\n"
        "from hrlkit.plugins.car import NumpyVehicle\n"
    )
    (tmp_path / "core" / "cli.py").write_text("from hrlkit.plugins.city import load_map\n")
    found = violations(tmp_path)
    assert [line.split(": ", 1)[0] for line in found] == [
        "core/cli.py:1",
        "plugins/city/drive.py:1",
        "plugins/city/drive.py:2",
        "plugins/city/drive.py:4",
    ], found
