"""Deferred imports (lazy_module) and modules made unimportable for a while (numba's optional probes)."""
import sys

import pytest

from evtms.core import imports


@pytest.fixture
def probe_module(tmp_path, monkeypatch):
    """A module of its own on the path, not imported yet (removed from sys.modules afterwards)."""
    name = "evtms_test_probe_module"
    (tmp_path / f"{name}.py").write_text("VALUE = 41\n\ndef double(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, name, raising=False)
    yield name
    sys.modules.pop(name, None)


def test_a_lazy_module_imports_on_first_use(probe_module):
    lazy = imports.lazy_module(probe_module)
    assert probe_module not in sys.modules and repr(lazy) == f"<lazy module {probe_module!r}>"
    assert lazy.double(lazy.VALUE) == 82
    module = sys.modules[probe_module]
    lazy.VALUE = 42  # sets the module's attribute, so a monkeypatch of either is seen by both
    assert module.VALUE == 42 and "double" in dir(lazy)
    del lazy.VALUE
    assert not hasattr(module, "VALUE")
    with pytest.raises(AttributeError):
        lazy.VALUE  # noqa: B018


@pytest.mark.parametrize("name", ["", ".relative", None])
def test_a_lazy_module_needs_an_absolute_name(name):
    with pytest.raises(ValueError, match="lazy_module: expected an absolute module name"):
        imports.lazy_module(name)


def test_unimportable_modules_import_again_afterwards(probe_module):
    with imports.unimportable(probe_module, "json"):
        with pytest.raises(ImportError):
            __import__(probe_module)
        assert __import__("json") is sys.modules["json"]  # an imported module stays as it is
    assert probe_module not in sys.modules
    assert __import__(probe_module).VALUE == 41


def test_numba_probes_are_skipped_only_when_asked(monkeypatch, probe_module):
    monkeypatch.setattr(imports, "NUMBA_PROBES", (probe_module,))
    monkeypatch.setitem(imports._SKIP, "probes", False)
    with imports.numba_probes_skipped():
        assert __import__(probe_module).VALUE == 41  # a user's process: nothing changes
    del sys.modules[probe_module]
    imports.skip_numba_probes()
    with imports.numba_probes_skipped():
        with pytest.raises(ImportError):
            __import__(probe_module)
    assert __import__(probe_module).VALUE == 41


def test_pyyaml_is_kept_from_numba_only_without_a_numba_configuration_file(monkeypatch, tmp_path):
    monkeypatch.setitem(imports._SKIP, "probes", True)
    for name in ("yaml", "cffi"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.chdir(tmp_path)
    with imports.numba_probes_skipped():
        assert sys.modules["yaml"] is None and sys.modules["cffi"] is None
    (tmp_path / imports.NUMBA_CONFIG_FILE).write_text("opt: 3\n")
    with imports.numba_probes_skipped():
        assert "yaml" not in sys.modules and sys.modules["cffi"] is None  # numba reads the file with PyYAML
    assert "yaml" not in sys.modules and "cffi" not in sys.modules
