"""The import graph: packages point one way, and service's wings point down their order."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# service's wings, top to bottom ("" the root modules): a module may import its own wing or any
# wing below it.
WINGS = ("cli", "opcua", "web", "jobs", "virtual", "robot", "", "store")
# Leaves of the root that every wing, the store included, may import.
LEAVES = {"service.errors", "service.settings", "service.problems"}
# What each top-level package may import of the project.
ALLOWED = {
    "api_schemas": {"api_schemas"},
    "planning": {"planning", "api_schemas"},
    "thermal": {"thermal", "api_schemas"},
    "service": {"service", "planning", "thermal", "api_schemas"},
}


@functools.cache
def _parsed(path: Path) -> ast.Module:
    """Each file parsed once for all the tests of this module (parsing is most of their time)."""
    return ast.parse(path.read_text())


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(_parsed(path)):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def _wing(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 and parts[1] in WINGS else ""


def _modules(package: str) -> list[Path]:
    return sorted((REPO / package).rglob("*.py"))


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_packages_import_only_what_they_may(package: str) -> None:
    bad = [
        (str(p.relative_to(REPO)), m)
        for p in _modules(package)
        for m in _imports(p)
        if m.split(".")[0] in ALLOWED and m.split(".")[0] not in ALLOWED[package]
    ]
    assert not bad, bad


def test_service_wings_import_only_downwards() -> None:
    bad = []
    for p in _modules("service"):
        rel = p.relative_to(REPO).with_suffix("")
        own = _wing(".".join(rel.parts) + ".x")
        for m in _imports(p):
            if m.split(".")[0] != "service" or m == "service" or m in LEAVES:
                continue
            if WINGS.index(_wing(m + ".x")) < WINGS.index(own):
                bad.append((str(p.relative_to(REPO)), m))
    assert not bad, bad


def test_the_wing_rule_catches_an_upward_import(tmp_path: Path) -> None:
    """The check itself: a store module importing the web app is an upward import."""
    mod = tmp_path / "m.py"
    mod.write_text("from service.web.app import create_app\n")
    (m,) = _imports(mod)
    assert WINGS.index(_wing(m + ".x")) < WINGS.index(_wing("service.store.sql.x"))


# --- package faces -----------------------------------------------------------------------------
# service reaches planning and thermal through their faces: a package's ``__init__`` (the names
# in its ``__all__``), ``planning.errors``, and thermal's flat top-level modules (one concept
# each, named as its public modules in ``thermal/__init__``). Inner modules are private.
# Deep imports left when this test was written, in files of other areas or past faces that do
# not export the name yet (or whose face would import trimesh into a light command): each may
# not spread, and must leave this list once it goes through a face.
KNOWN_DEEP: dict[str, set[str]] = {}


def _module_path(module: str) -> Path:
    return REPO / module.replace(".", "/")


def _public_names(package: str) -> set[str]:
    tree = ast.parse((_module_path(package) / "__init__.py").read_text())
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else []
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return set(ast.literal_eval(node.value))  # type: ignore[union-attr]
    return set()


def _face_problem(module: str, names: list[str]) -> str | None:
    """Why importing ``names`` from ``module`` passes a face, or None when it does not."""
    parts = module.split(".")
    if (_module_path(module) / "__init__.py").is_file():
        hidden = [n for n in names if n not in _public_names(module)]
        return f"{module} does not export {hidden}" if hidden else None
    if module == "planning.errors" or (parts[0] == "thermal" and len(parts) == 2):
        return None
    return f"{module} is an inner module"


def _deep_imports(path: Path) -> list[tuple[str, str]]:
    found = []
    for node in ast.walk(_parsed(path)):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            module, names = node.module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            found += [(a.name, f"import {a.name}") for a in node.names
                      if a.name.split(".")[0] in ("planning", "thermal") and "." in a.name]  # fmt: skip
            continue
        else:
            continue
        if module.split(".")[0] in ("planning", "thermal"):
            problem = _face_problem(module, names)
            if problem:
                found.append((module, problem))
    return found


def test_service_imports_planning_and_thermal_only_through_their_faces() -> None:
    bad, seen = [], set()
    for p in _modules("service"):
        rel = p.relative_to(REPO).as_posix()
        for module, problem in _deep_imports(p):
            if module in KNOWN_DEEP.get(rel, set()):
                seen.add((rel, module))
            else:
                bad.append(f"{rel}: {problem}")
    gone = [f"{r}: {m} (through a face now: drop it from KNOWN_DEEP)"
            for r, ms in KNOWN_DEEP.items() for m in ms if (r, m) not in seen]  # fmt: skip
    assert not bad + gone, "\n".join(bad + gone)


@pytest.mark.parametrize(
    "face", ["api_schemas", "planning.export", "planning.sequencing", "thermal.femu"]
)
def test_a_lazy_face_gives_its_names_whatever_was_imported_first(face: str) -> None:
    """A name of a lazy face (PEP 562) that is also a submodule's name would turn into that
    module once the submodule is imported from elsewhere: every public name stays itself."""
    import importlib
    import pkgutil
    import types

    package = importlib.import_module(face)
    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{face}.{info.name}")
    modules = [n for n in package.__all__ if isinstance(getattr(package, n), types.ModuleType)]
    assert not modules, f"{face}: {modules} resolve to modules, not the names it exports"


def test_the_face_rule_catches_an_inner_module_and_an_unexported_name() -> None:
    assert _face_problem("planning.coverage.plan", ["cell_occluders"]) is not None
    assert _face_problem("planning.coverage", ["no_such_name"]) is not None
    assert _face_problem("planning.coverage", ["plan_setups"]) is None
    assert _face_problem("thermal.laminate", ["paper_cfrp"]) is None


# --- the error tree ----------------------------------------------------------------------------
# Every exception the project raises derives from api_schemas.errors.ThermoplanError, except
# where a protocol dictates the built-in type: pydantic validators (ValueError), a module's
# ``__getattr__`` (AttributeError), ``json.dumps``' default hook (TypeError), abstract methods
# (NotImplementedError). Anything else raised from outside the tree must be listed below (and
# leave the list once it raises from the tree); none is left.
PROTOCOL_RAISES = {
    ("api_schemas/__init__.py", "__getattr__", "AttributeError"),
    ("api_schemas/lazy.py", "__getattr__", "AttributeError"),
    ("service/web/middleware.py", "_canonical_default", "TypeError"),
    ("service/store/sql_base.py", "_columns", "NotImplementedError"),
    ("service/store/sql_base.py", "_connect", "NotImplementedError"),
}
KNOWN_BUILTIN_RAISES: set[tuple[str, str, str]] = set()
_BUILTIN_ERRORS = {
    name
    for name, obj in vars(__import__("builtins")).items()
    if isinstance(obj, type) and issubclass(obj, BaseException)
}


def _builtin_raises(path: Path, root: Path = REPO) -> set[tuple[str, str, str]]:
    """``(file, function, exception)`` of each ``raise`` of a built-in exception, outside
    pydantic validators (functions decorated with a ``*validator``)."""
    rel, out = path.relative_to(root).as_posix(), set()
    stack: list[tuple[ast.AST, ast.AST | None]] = [(_parsed(path), None)]
    while stack:
        node, fn = stack.pop()
        for child in ast.iter_child_nodes(node):
            inner = child if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) else fn
            stack.append((child, inner))
            if not isinstance(child, ast.Raise) or child.exc is None:
                continue
            exc = child.exc.func if isinstance(child.exc, ast.Call) else child.exc
            name = exc.id if isinstance(exc, ast.Name) else ""
            decorators = getattr(fn, "decorator_list", [])
            if name in _BUILTIN_ERRORS and not any(
                "validator" in ast.unparse(d) for d in decorators
            ):
                out.add((rel, getattr(fn, "name", "<module>"), name))
    return out


def test_every_raised_error_is_in_the_error_tree() -> None:
    found = {r for pkg in ALLOWED for p in _modules(pkg) for r in _builtin_raises(p)}
    allowed = PROTOCOL_RAISES | KNOWN_BUILTIN_RAISES
    assert not found - allowed, sorted(found - allowed)
    assert not KNOWN_BUILTIN_RAISES - found, f"fixed: drop {sorted(KNOWN_BUILTIN_RAISES - found)}"


def test_the_raise_scan_sees_a_builtin_raise(tmp_path: Path) -> None:
    mod = tmp_path / "m.py"
    mod.write_text("def f(x):\n    if x:\n        raise ValueError(x)\n")
    assert _builtin_raises(mod, tmp_path) == {("m.py", "f", "ValueError")}


# --- Any in service signatures -----------------------------------------------------------------
# ``Any`` in a signature of service/ is allowed only for JSON passed through: the value type of a
# JSON object (``dict[str, Any]``, ``Mapping[str, Any]``, at any depth); a whole JSON document
# is ``pydantic.JsonValue``, whatever its parameter is called. Every other ``Any`` fails (type the
# code: pydantic models, TypedDicts, Protocols such as service.web.deps.AppState or the ISA-95
# structures of service.opcua.structures, ``Annotated[Principal, Depends(...)]`` aliases); a
# file that cannot yet would be counted in KNOWN_ANY, its count lowered as it gets typed.
KNOWN_ANY: dict[str, int] = {}  # none left: every service signature is typed


def _any_nodes(annotation: ast.expr | None) -> list[ast.AST]:
    """The ``Any`` names in ``annotation`` that are not the value type of a JSON object."""
    if annotation is None:
        return []
    json_values: set[int] = set()
    for node in ast.walk(annotation):
        if isinstance(node, ast.Subscript) and ast.unparse(node.value) in ("dict", "Mapping"):
            key_value = node.slice.elts if isinstance(node.slice, ast.Tuple) else []
            if len(key_value) == 2 and ast.unparse(key_value[0]) == "str":
                json_values.add(id(key_value[1]))
    return [
        n
        for n in ast.walk(annotation)
        if (isinstance(n, ast.Name) and n.id == "Any") and id(n) not in json_values
    ]


def any_in_signatures(source: str | ast.Module) -> list[str]:
    """``function:parameter`` for each non-JSON ``Any`` in the signatures of ``source``."""
    out = []
    for fn in ast.walk(ast.parse(source) if isinstance(source, str) else source):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        a = fn.args
        params = [*a.posonlyargs, *a.args, *a.kwonlyargs, *filter(None, (a.vararg, a.kwarg))]
        for p in params:
            out += [f"{fn.name}:{p.arg}"] * len(_any_nodes(p.annotation))
        out += [f"{fn.name}:return"] * len(_any_nodes(fn.returns))
    return out


def test_any_in_service_signatures_only_for_json_passthrough() -> None:
    bad = []
    for p in _modules("service"):
        rel = p.relative_to(REPO).as_posix()
        found = any_in_signatures(_parsed(p))
        limit = KNOWN_ANY.get(rel, 0)
        if len(found) > limit:
            bad.append(f"{rel}: {len(found)} Any (allowed {limit}): {found}")
        elif len(found) < limit:
            bad.append(f"{rel}: {len(found)} Any now: lower KNOWN_ANY to {len(found)}")
    assert not bad, "\n".join(bad)


def test_the_any_count_tells_json_from_the_rest() -> None:
    src = (
        "def f(a: Any, body: Any, c: dict[str, Any], d: list[Mapping[str, Any]],\n"
        "      e: dict[int, Any], g: Callable[..., Any]) -> tuple[dict[str, Any], Any]: ...\n"
    )
    assert sorted(any_in_signatures(src)) == ["f:a", "f:body", "f:e", "f:g", "f:return"]
