"""Type-annotation coverage of the public API (issue 11: "Public API fully type-annotated").

Every public callable defined in a ``cdpr_pin`` module (module-level functions, classes,
their public methods, ``__init__``/``__call__`` and properties) must annotate each parameter
and its return, so coverage cannot regress; ``mypy`` (configured in ``pyproject.toml``, run by
``.ci/run``) checks that the annotations are right. The whole package is covered,
``cdpr_pin.calibration`` (with ``calibration.dynamic``) included.

``python tests/test_typing.py`` prints the fraction of public parameters and returns typed.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import pkgutil
from collections.abc import Callable, Iterator
from types import ModuleType

import cdpr_pin

_DUNDERS_CHECKED = ("__init__", "__call__")


def _modules() -> Iterator[ModuleType]:
    for info in pkgutil.walk_packages(cdpr_pin.__path__, "cdpr_pin."):
        name = info.name
        if any(p.startswith("_") for p in name.split(".")[1:]):
            continue
        yield importlib.import_module(name)


def _public(name: str) -> bool:
    return not name.startswith("_") or name in _DUNDERS_CHECKED


def public_callables() -> Iterator[tuple[str, Callable[..., object]]]:
    """(qualified name, function) of every public function and method in the package."""
    seen: set[int] = set()
    for module in [cdpr_pin, *_modules()]:
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj) and id(obj) not in seen:
                seen.add(id(obj))
                yield f"{module.__name__}.{name}", obj
            elif inspect.isclass(obj) and id(obj) not in seen:
                seen.add(id(obj))
                yield from _methods(f"{module.__name__}.{name}", obj)


def _methods(qualname: str, cls: type) -> Iterator[tuple[str, Callable[..., object]]]:
    for name, attr in vars(cls).items():
        if not _public(name):
            continue
        if isinstance(attr, (staticmethod, classmethod)):
            attr = attr.__func__
        elif isinstance(attr, property):
            attr = attr.fget
        elif isinstance(attr, functools.cached_property):
            attr = attr.func
        # written in the class (dataclass-generated methods have no source file: their
        # annotations are the fields')
        if inspect.isfunction(attr) and not attr.__code__.co_filename.startswith("<"):
            if attr.__qualname__.startswith(cls.__qualname__):
                yield f"{qualname}.{name}", attr


def missing_annotations(func: Callable[..., object]) -> list[str]:
    """Names of the parameters of ``func`` (and ``return``) that carry no annotation."""
    signature = inspect.signature(func)
    params = list(signature.parameters.values())
    if params and params[0].name in ("self", "cls"):
        params = params[1:]
    missing = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    if signature.return_annotation is inspect.Signature.empty:
        missing.append("return")
    return missing


def coverage() -> tuple[int, int, int, int]:
    """(typed parameters, parameters, typed returns, functions) over the public API."""
    typed = total = returns = functions = 0
    for _, func in public_callables():
        signature = inspect.signature(func)
        params = [p for p in signature.parameters.values() if p.name not in ("self", "cls")]
        total += len(params)
        typed += sum(p.annotation is not inspect.Parameter.empty for p in params)
        functions += 1
        returns += signature.return_annotation is not inspect.Signature.empty
    return typed, total, returns, functions


def test_the_walk_finds_the_public_api() -> None:
    names = {name for name, _ in public_callables()}
    assert "cdpr_pin.model.loader.thesis_robot" in names
    assert "cdpr_pin.dk.solver.direct_kinematics" in names
    assert "cdpr_pin.calibration.calibrate" in names
    assert "cdpr_pin.calibration.dynamic.method.calibrate_dynamic" in names
    assert len(names) > 300


def test_every_public_callable_is_fully_annotated() -> None:
    untyped = {name: m for name, func in public_callables() if (m := missing_annotations(func))}
    assert not untyped, "public callables without annotations (parameter names):\n" + "\n".join(
        f"  {name}: {', '.join(missing)}" for name, missing in sorted(untyped.items())
    )


def test_missing_annotations_detects_a_gap() -> None:
    def half(x: float, y) -> float:
        return x

    def no_return(x: float):
        return x

    assert missing_annotations(half) == ["y"]
    assert missing_annotations(no_return) == ["return"]


if __name__ == "__main__":
    typed, total, returns, functions = coverage()
    print(f"public parameters typed: {typed}/{total} = {typed / total:.1%}")
    print(f"public returns typed:    {returns}/{functions} = {returns / functions:.1%}")
