"""WLTC Class 3b data against UN GTR No. 15 reference sums."""
import numpy as np
import pytest

from evtms.model.cycles import cycle_speed_meters_per_second, wltc_class3b_kilometers_per_hour
from evtms.core.parameters import ParameterError


def test_wltc_class3b_reference_sums():
    v = wltc_class3b_kilometers_per_hour()
    assert len(v) == 1801
    assert v.sum() == pytest.approx(83758.6, abs=0.05)
    assert v.max() == pytest.approx(131.3)
    assert v.sum() / 3.6 / 1000 == pytest.approx(23.27, abs=0.01)  # km at 1 Hz
    assert v[0] == 0 and v[-1] == 0


def test_repeats_give_3600_seconds():
    v = cycle_speed_meters_per_second("wltc3b", repeats=2)
    assert len(v) == 3601  # 0 … 3600 s
    assert v.sum() == pytest.approx(2 * 83758.6 / 3.6, rel=1e-9)


@pytest.mark.parametrize("name", ["udds", "hwfet"])
def test_fastsim_cycles(name):
    v = cycle_speed_meters_per_second(name)
    assert len(v) > 700 and np.all(v >= 0) and v.max() > 20


def test_parked_and_unknown():
    assert np.all(cycle_speed_meters_per_second("parked", duration_seconds=100) == 0)
    with pytest.raises(ParameterError, match="Scenario.cycle"):
        cycle_speed_meters_per_second("nedc")


def _changed_key_writes_a_new_trace(monkeypatch, tmp_path, cycle: str, part: str, changed) -> None:
    """One trace cached; with ``simulation.<part>`` replaced by ``changed``, the same drive is cached again."""
    from evtms.model import simulation

    monkeypatch.setattr(simulation, "cache_dir", lambda: tmp_path)
    args = ("model3-sr", "model3-sr", cycle, 1, None, 1.2, 1.0, 216e6)
    simulation._cached_trace.__wrapped__(*args)
    monkeypatch.setattr(simulation, part, changed)
    simulation._cached_trace.__wrapped__(*args)
    assert len(list((tmp_path / "traces").glob("*.npz"))) == 2


def test_trace_cache_key_covers_the_cycle_file(monkeypatch, tmp_path):
    """A changed WLTC data file is a different drive: the on-disk trace cache key holds the file's content hash."""
    import hashlib

    from evtms.core.paths import data_file
    from evtms.model.cycles import cycle_file_digest

    assert cycle_file_digest("wltc3b") == hashlib.sha256(data_file("wltc_class3b.csv").read_bytes()).hexdigest()
    assert cycle_file_digest("udds") == ""  # FASTSim's cycles: the FASTSim version is in the key
    _changed_key_writes_a_new_trace(monkeypatch, tmp_path, "wltc3b", "cycle_file_digest", lambda cycle: "another file")


def test_trace_cache_key_covers_the_powertrain_sources_and_no_others(monkeypatch, tmp_path):
    """The trace key hashes the sources the powertrain reaches through its imports: an edit there is a new
    trace, an edit to the thermal model (cosim, the cabin, the heat pump) keeps the cached traces."""
    import shutil

    from evtms.core import jit

    closure = jit.import_closure("evtms.model.powertrain")
    for name in ("evtms.model.powertrain", "evtms.model.cycles", "evtms.components.road",
                 "evtms.components.battery", "evtms.core.parameters", "evtms.model"):
        assert name in closure
    for name in ("evtms.model.cosim", "evtms.components.cabin", "evtms.components.heat_pump",
                 "evtms.model.simulation", "evtms.studies.optimize"):
        assert name not in closure
    copy = tmp_path / "evtms"
    shutil.copytree(jit.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__", "data"))
    monkeypatch.setattr(jit, "PACKAGE_DIR", copy)
    hashes = []
    for edited in (None, "model/cosim.py", "components/cabin.py", "model/powertrain.py", "components/road.py"):
        if edited:
            with open(copy / edited, "a", encoding="utf-8") as f:
                f.write("\n# edited\n")
        jit.closure_hash.cache_clear()
        hashes.append(jit.closure_hash("evtms.model.powertrain"))
    jit.closure_hash.cache_clear()
    assert hashes[0] == hashes[1] == hashes[2] and len({hashes[2], hashes[3], hashes[4]}) == 3
    monkeypatch.undo()
    jit.closure_hash.cache_clear()
    _changed_key_writes_a_new_trace(monkeypatch, tmp_path, "udds", "closure_hash", lambda module: "other sources")


def test_the_import_closures_are_kept_under_the_hash_of_the_sources(monkeypatch, tmp_path):
    """The powertrain's import closure is parsed once per set of sources: later processes read it from the cache
    folder; an edited copy of the package (another source hash) or a corrupt file parses the sources again."""
    import shutil

    from evtms.core import jit

    monkeypatch.setenv("EVTMS_CACHE_DIR", str(tmp_path / "cache"))
    parsed = jit.import_closure("evtms.model.powertrain")
    (memo,) = (tmp_path / "cache" / "closures").iterdir()
    assert memo.name == f"{jit.SOURCE_HASH}.json"
    real_parse = jit._parsed_closure
    monkeypatch.setattr(jit, "_parsed_closure", lambda module: pytest.fail("parsed again"))
    assert jit.import_closure("evtms.model.powertrain") == parsed
    memo.write_bytes(memo.read_bytes()[:-3])  # a cut file fails its checksum: parsed again
    calls = []
    monkeypatch.setattr(jit, "_parsed_closure", lambda module: calls.append(module) or real_parse(module))
    assert jit.import_closure("evtms.model.powertrain") == parsed and calls == ["evtms.model.powertrain"]
    copy = tmp_path / "evtms"
    shutil.copytree(jit.PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__", "data"))
    with open(copy / "model" / "powertrain.py", "a", encoding="utf-8") as f:
        f.write("\nfrom evtms.model import cosim  # edited\n")
    monkeypatch.setattr(jit, "PACKAGE_DIR", copy)
    assert "evtms.model.cosim" in jit.import_closure("evtms.model.powertrain") and len(calls) == 2
    assert len(list((tmp_path / "cache" / "closures").iterdir())) == 2


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 cut", b"\x93NUMPY garbage"], ids=["empty", "truncated", "garbage"])
def test_corrupt_trace_cache_entry_is_rebuilt(monkeypatch, tmp_path, content):
    """An empty, truncated or corrupt cached trace (power loss, disk full) is rebuilt, not a crash."""
    from evtms.model import simulation

    monkeypatch.setattr(simulation, "cache_dir", lambda: tmp_path)
    args = ("model3-sr", "model3-sr", "udds", 1, None, 1.2, 1.0, 216e6)
    good = simulation._cached_trace.__wrapped__(*args)
    (file,) = (tmp_path / "traces").glob("*.npz")
    file.write_bytes(content)
    again = simulation._cached_trace.__wrapped__(*args)
    np.testing.assert_array_equal(again.pwr_battery_watts, good.pwr_battery_watts)
    assert sorted(p.name for p in (tmp_path / "traces").iterdir()) == [file.name]  # rewritten, no temporary left


@pytest.mark.parametrize("package", ["fastsim", "numpy", "numba", "CoolProp"])
def test_the_version_in_the_trace_key_is_the_installed_version(package):
    """Read from the package's dist-info folder name, it is what importlib.metadata reads from the file."""
    from importlib import metadata

    from evtms.model import simulation
    assert simulation._version(package) == metadata.version(package)
