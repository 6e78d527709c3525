"""The import rule of the package: layers core → components → model → studies → app.

A module imports only from lower layers, or from modules listed before it in its own layer's
``__all__`` (the layer's table of contents); no evtms import inside a function; no cycle.  A
deferred import, ``lazy_module("evtms.<layer>.<name>")`` (:mod:`evtms.core.imports`), counts as an
import of that module and follows the same rule; its name must be a string literal.
"""
import ast
import importlib
import pathlib

import pytest

import evtms

LAYERS = ("core", "components", "model", "studies", "app")
PACKAGE = pathlib.Path(evtms.__file__).parent
TOP_LEVEL = {"__init__", "__main__"}


def _rank(module: str) -> tuple[int, int]:
    """(layer index, position in the layer) of ``evtms.<layer>.<name>``; the top level ranks above everything."""
    parts = module.split(".")
    if len(parts) < 2 or parts[1] not in LAYERS:
        return (len(LAYERS), 0)
    layer = LAYERS.index(parts[1])
    if len(parts) == 2:
        return (layer, -1)
    order = importlib.import_module(f"evtms.{parts[1]}").__all__
    return (layer, order.index(parts[2]))


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        name = ".".join(rel.parts)
        yield name.removesuffix(".__init__"), path


def _lazy_target(call: ast.Call) -> str | None:
    """The module a ``lazy_module(...)`` call names (``"?"`` when not a string literal), else ``None``."""
    func = call.func.id if isinstance(call.func, ast.Name) else getattr(call.func, "attr", None)
    if func != "lazy_module":
        return None
    arg = call.args[0] if len(call.args) == 1 and not call.keywords else None
    return arg.value if isinstance(arg, ast.Constant) and isinstance(arg.value, str) else "?"


def _evtms_imports(tree):
    """(line, imported module, inside a function) of every evtms import of a module's syntax tree, deferred
    ones (``lazy_module``) included; a deferred import of a name that is not a string literal is ``"?"``."""
    def walk(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            lazy = _lazy_target(child) if isinstance(child, ast.Call) else None
            if lazy is not None and (lazy == "?" or lazy.split(".")[0] == "evtms"):
                yield child.lineno, lazy, in_function
            elif isinstance(child, ast.ImportFrom) and child.module and child.module.split(".")[0] == "evtms":
                for alias in child.names:
                    full = f"{child.module}.{alias.name}"
                    target = full if _is_module(full) else child.module
                    yield child.lineno, target, in_function
            elif isinstance(child, ast.Import):
                for alias in child.names:
                    if alias.name.split(".")[0] == "evtms":
                        yield child.lineno, alias.name, in_function
            yield from walk(child, inner)
    yield from walk(tree, False)


def _is_module(name: str) -> bool:
    rel = pathlib.Path(*name.split("."))
    return (PACKAGE.parent / rel).with_suffix(".py").exists() or (PACKAGE.parent / rel / "__init__.py").exists()


def test_every_layer_lists_each_of_its_modules_once():
    for layer in LAYERS:
        listed = importlib.import_module(f"evtms.{layer}").__all__
        present = sorted(p.stem for p in (PACKAGE / layer).glob("*.py") if p.stem != "__init__")
        assert sorted(listed) == present, layer
        assert len(set(listed)) == len(listed), layer


def test_only_the_entry_points_stay_at_the_top_level():
    assert {p.stem for p in PACKAGE.glob("*.py")} == TOP_LEVEL
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} == set(LAYERS)


@pytest.mark.parametrize("module,path", list(_modules()), ids=lambda v: str(v) if isinstance(v, str) else "")
def test_imports_go_down_only(module, path):
    bad = _violations(module, ast.parse(path.read_text(encoding="utf-8")))
    assert not bad, "\n".join(bad)


def _violations(module: str, tree) -> list[str]:
    """What breaks the rule in the syntax tree of ``module``, one line each."""
    here = _rank(module)
    bad = []
    for line, target, in_function in _evtms_imports(tree):
        if in_function:
            bad.append(f"line {line}: evtms import inside a function ({target})")
        if target == "?":
            bad.append(f"line {line}: lazy_module of a name that is not a string literal")
            continue
        if module.split(".")[-1] in TOP_LEVEL or module == "evtms":
            continue  # the package's front door imports whatever it exposes
        if module.count(".") == 1:  # a layer's table of contents imports nothing
            bad.append(f"line {line}: a layer's __init__ imports {target}")
            continue
        if not _rank(target) < here:
            bad.append(f"line {line}: {module} imports {target}, which is not below it")
    return bad


def test_the_rule_catches_an_upward_import():
    """The checker itself: an import of the app from a component is reported."""
    tree = ast.parse("from evtms.app.cli import main\n\ndef f():\n    from evtms.core import paper\n")
    found = list(_evtms_imports(tree))
    assert [(t, f) for _, t, f in found] == [("evtms.app.cli", False), ("evtms.core.paper", True)]
    assert not _rank("evtms.app.cli") < _rank("evtms.components.cabin")
    assert _rank("evtms.core.paper") < _rank("evtms.components.cabin")


def test_the_rule_reads_a_deferred_import_as_an_import():
    """``lazy_module("evtms....")`` is an import: found at module level, inside a function, and upward."""
    tree = ast.parse('from evtms.core.imports import lazy_module\n'
                     'cli = lazy_module("evtms.app.cli")\n'
                     'numpy = lazy_module("numpy")\n'
                     'def f():\n    return lazy_module("evtms.studies.gsa")\n'
                     'other = imports.lazy_module(NAME)\n')
    found = [(t, f) for _, t, f in _evtms_imports(tree)]
    assert found == [("evtms.core.imports", False), ("evtms.app.cli", False), ("evtms.studies.gsa", True),
                     ("?", False)]
    assert _violations("evtms.components.cabin", tree) == [
        "line 2: evtms.components.cabin imports evtms.app.cli, which is not below it",
        "line 5: evtms import inside a function (evtms.studies.gsa)",
        "line 5: evtms.components.cabin imports evtms.studies.gsa, which is not below it",
        "line 6: lazy_module of a name that is not a string literal"]
    assert _violations("evtms.app.cli", ast.parse('gsa = lazy_module("evtms.studies.gsa")\n')) == []


def test_the_command_line_defers_the_studies():
    """The command line's deferred imports are seen by the rule (the check is not vacuous)."""
    tree = ast.parse((PACKAGE / "app" / "cli.py").read_text(encoding="utf-8"))
    deferred = {t for _, t, _ in _evtms_imports(tree) if t.startswith("evtms.studies.")}
    assert {"evtms.studies.optimize", "evtms.studies.gsa", "evtms.studies.calibration"} <= deferred
