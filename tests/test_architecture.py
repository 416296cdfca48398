"""The layering of the package (docs/architecture.md), checked on the source.

Lower layers never import higher ones; subpackages of the same layer do not import each
other; no module imports another module's private names. Lazy imports inside functions count
too (they are imports all the same).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "cdpr_pin"

#: layer of each top-level unit of the package, from the bottom up
LAYERS = {
    "exceptions": 0,
    "warnings": 0,
    "resources": 1,
    "reporting": 1,
    "outputs": 2,
    "tables": 3,
    "kinematics": 4,
    "model": 5,
    "statics": 6,
    "simulation": 6,
    "importers": 7,
    "experiments": 8,
    "dk": 9,
    "calibration": 10,
    "sensitivity": 10,
    "viewer": 10,
    "studies": 11,
    "app": 12,
}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def _imports(tree: ast.AST, module: str, is_package: bool):
    """(imported module, imported names) of every import statement, made absolute."""
    base = module.split(".") if is_package else module.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join([*base[: len(base) - node.level + 1], node.module or ""])
                target = target.rstrip(".")
            else:
                target = node.module or ""
            yield target, tuple(a.name for a in node.names)


def _unit(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "cdpr_pin" else None


def _violations():
    out = []
    for module, path in _modules():
        unit = _unit(module)
        if unit is None:  # cdpr_pin/__init__.py: the public facade, lazy re-exports
            continue
        if unit not in LAYERS:
            out.append(f"{module}: top-level unit {unit!r} has no layer in LAYERS")
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for target, names in _imports(tree, module, path.name == "__init__.py"):
            other = _unit(target)
            if target == "cdpr_pin":  # `from cdpr_pin import statics`: units by name
                units = [n for n in names if n in LAYERS]
            else:
                units = [other] if other else []
            for u in units:
                if LAYERS[u] > LAYERS[unit] or (LAYERS[u] == LAYERS[unit] and u != unit):
                    out.append(
                        f"{module} imports {target} ({u}, layer {LAYERS[u]}) from layer "
                        f"{LAYERS[unit]} ({unit})"
                    )
            if target.startswith("cdpr_pin") and target != module:
                private = [n for n in names if n.startswith("_") and not n.startswith("__")]
                if private:
                    out.append(f"{module} imports private names {private} from {target}")
    return out


def test_layers_and_private_names():
    problems = _violations()
    assert not problems, "\n".join(problems)


def test_cable_length_formula_has_two_homes():
    """Eq. (2.23), ``l = r (pi - psi) + |rho|``, is written in the numpy reference and in the
    fast kernel tested against it, and nowhere else (one home per formula)."""
    pattern = re.compile(r"\((?:np\.|math\.|_)?(?:pi|PI) - \w+\) \+")
    homes = sorted(
        str(path.relative_to(PACKAGE.parent))
        for path in PACKAGE.rglob("*.py")
        if pattern.search(path.read_text(encoding="utf-8"))
    )
    assert homes == ["cdpr_pin/kinematics/cables.py", "cdpr_pin/kinematics/fast.py"], homes
