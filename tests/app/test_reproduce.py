"""`evtms reproduce` and evtms.core.paths: empty flags rejected, failures leave nothing behind, executed copies
carry no run-specific metadata, output folders come from the repository, data files match their recorded hashes."""
import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from evtms.app import cli, reproduce
from evtms.core import paths
from evtms.app.reproduce import (INJECTED_CELL_ID, NotebookError, _figures_parameter, _run_parallel, normalize_executed,
                                 run_notebook)


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "evtms", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("flag", ["--out", "--only"])
def test_empty_flag_is_one_line_exit_2(flag, tmp_path):
    p = run("reproduce", flag, "", cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and flag in p.stderr
    assert not any(tmp_path.iterdir())


def _notebook(path, *sources):
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    params = nbformat.v4.new_code_cell("quick = False\nfigures_dir = None", id="params")
    params.metadata["tags"] = ["parameters"]
    nb.cells = [params] + [nbformat.v4.new_code_cell(s, id=f"c{i}") for i, s in enumerate(sources)]
    nbformat.write(nb, path)
    return path


def test_failed_notebook_leaves_nothing_and_names_the_cell(tmp_path):
    src = _notebook(tmp_path / "99_fails.ipynb",
                    "import matplotlib.pyplot as plt\nfrom evtms.app import plotting\n"
                    "plotting.save(plt.figure(), figures_dir, 'written_before_the_failure')",
                    "raise RuntimeError('boom')")
    out = tmp_path / "out"
    with pytest.raises(NotebookError) as info:
        run_notebook(src, out, quick=True, progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert "99_fails.ipynb" in message and "cell 3" in message and "RuntimeError: boom" in message
    log = Path(re.search(r"traceback in (\S+)$", message).group(1))
    assert "boom" in log.read_text()
    shutil.rmtree(log.parent)
    assert not out.exists()  # neither the executed copy nor the figure written before the failure


def test_executed_copy_is_normalised(tmp_path):
    src = _notebook(tmp_path / "98_ok.ipynb", "print(quick)")
    target = run_notebook(src, tmp_path / "out", quick=True, progress=False)
    nb = json.loads(target.read_text())
    assert set(nb["metadata"]["papermill"]) <= {"default_parameters", "parameters", "version"}
    injected = [c for c in nb["cells"] if "injected-parameters" in c["metadata"].get("tags", [])]
    assert [c["id"] for c in injected] == [INJECTED_CELL_ID]
    for cell in nb["cells"]:
        assert "papermill" not in cell["metadata"] and "execution" not in cell["metadata"]
    assert str(tmp_path) not in json.dumps([c.get("outputs", []) for c in nb["cells"]])
    assert (tmp_path / "out" / "papermill_runs" / "98_ok.timing.txt").exists()


def test_normalize_is_idempotent():
    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("x = 1", id="random-id")
    cell.metadata.update(tags=["injected-parameters"], papermill={"duration": 0.5},
                         execution={"iopub.status.idle": "2026-01-01T00:00:00Z"})
    nb.cells = [cell]
    nb.metadata["papermill"] = {"start_time": "t", "input_path": "/x", "parameters": {"quick": True}}
    assert normalize_executed(nb) == [(0, 0.5, "x = 1")]
    first = nbformat.writes(nb)
    normalize_executed(nb)
    assert nbformat.writes(nb) == first
    assert nb.cells[0]["id"] == INJECTED_CELL_ID and nb.metadata["papermill"] == {"parameters": {"quick": True}}


def test_parallel_notebooks_install_theirs_and_stop_at_a_failure(tmp_path):
    """Two kernels at once (quick): each notebook's copy and draft figure installed; a failure is one line,
    the failed notebook leaves nothing and the others are stopped."""
    figure = ("import matplotlib.pyplot as plt\nfrom evtms.app import plotting\n"
              "plotting.save(plt.figure(figsize=(2, 2)), figures_dir, '{name}')")
    books = [_notebook(tmp_path / f"9{i}_ok.ipynb", figure.format(name=f"fig{i}"), "print(quick)") for i in range(2)]
    out = tmp_path / "out"
    done = _run_parallel(books, out, quick=True, jobs=2)
    assert sorted(p.name for p in done) == ["90_ok.ipynb", "91_ok.ipynb"]
    for i, book in enumerate(books):
        assert done[book] == out / "papermill_runs" / book.name and done[book].exists()
        assert (out / "figures" / f"fig{i}.png").exists()
        assert not (out / "figures" / f"fig{i}.pdf").exists()  # quick: a draft PNG only
    bad = _notebook(tmp_path / "97_fails.ipynb", "raise RuntimeError('boom')")
    with pytest.raises(NotebookError) as info:
        _run_parallel([bad, books[0]], tmp_path / "out2", quick=True, jobs=2)
    assert "\n" not in str(info.value) and "97_fails.ipynb" in str(info.value) and "boom" in str(info.value)
    shutil.rmtree(Path(re.search(r"traceback in (\S+)$", str(info.value)).group(1)).parent)
    assert not (tmp_path / "out2" / "papermill_runs" / "97_fails.ipynb").exists()


def test_quick_outputs_never_go_to_the_committed_folders(monkeypatch):
    monkeypatch.setattr(reproduce, "run_notebook", lambda *a, **k: pytest.fail("nothing should run"))
    with pytest.raises(reproduce.ParameterError) as info:
        reproduce.reproduce(quick=True, out=paths.REPO_ROOT)
    assert "--out" in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(reproduce.ParameterError, match="--jobs"):
        reproduce.reproduce(quick=True, jobs=0)
    seen = []
    monkeypatch.setattr(reproduce, "run_notebook", lambda path, out, quick=False: seen.append(out) or path)
    reproduce.reproduce(quick=True, only=["00"], jobs=1)
    assert seen == [paths.QUICK_OUT_DIR]
    assert reproduce.default_jobs(False) == 1


def test_committed_run_records_no_machine_path():
    assert _figures_parameter(paths.FIGURES_DIR) == "figures"


def test_figures_dir_from_the_repository_not_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.delenv(paths.STAGING_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    assert paths.figures_dir("figures") == paths.FIGURES_DIR
    assert paths.figures_dir(None) == paths.SCRATCH_FIGURES_DIR
    assert paths.figures_dir(tmp_path / "x") == tmp_path / "x"
    monkeypatch.setenv(paths.STAGING_ENV, str(tmp_path / "staged"))
    assert paths.figures_dir("figures") == tmp_path / "staged"


def test_notebook_defaults_write_to_scratch_not_the_committed_figures():
    for path in paths.NOTEBOOK_DIR.glob("[0-9][0-9]_*.ipynb"):
        nb = json.loads(path.read_text())
        (params,) = [c for c in nb["cells"] if "parameters" in c["metadata"].get("tags", [])]
        namespace = {}
        exec("".join(params["source"]), namespace)
        assert namespace["figures_dir"] is None, path.name


def test_data_files_match_recorded_sha256():
    """data/README.md records the hash of each input file (in data/, or in the package data evtms/data/)."""
    readme = (paths.DATA_DIR / "README.md").read_text()
    recorded = dict(re.findall(r"`((?:evtms/data/)?[\w.]+\.csv)`[^|]*?\| sha256 `([0-9a-f]{64})`", readme))
    assert "evtms/data/wltc_class3b.csv" in recorded
    for name, digest in recorded.items():
        assert hashlib.sha256((paths.REPO_ROOT / name).read_bytes()).hexdigest() == digest, name


def test_every_package_data_file_is_documented_and_read_through_data_file():
    """The files of evtms/data/ are the ones data/README.md lists there, and data_file finds each."""
    readme = (paths.DATA_DIR / "README.md").read_text()
    listed = set(re.findall(r"`evtms/data/([\w.]+)/?`", readme))
    shipped = {p.name for p in (paths.PACKAGE_DIR / "data").iterdir()}
    assert listed == shipped == {"wltc_class3b.csv", "whr_rule.json", "paper_calibrated.json", "vehicles"}
    sets = {p.name for p in (paths.PACKAGE_DIR / "data" / "vehicles").iterdir()}
    assert sets and all(n.endswith(".toml") for n in sets)
    for name in sets:
        assert paths.data_file("vehicles").joinpath(name).read_bytes() == \
            (paths.PACKAGE_DIR / "data" / "vehicles" / name).read_bytes()
    shipped.remove("vehicles")
    for name in shipped:
        assert paths.data_file(name).read_bytes() == (paths.PACKAGE_DIR / "data" / name).read_bytes()
        assert not (paths.DATA_DIR / name).exists(), f"{name} has one home, evtms/data/"


def test_reproduce_without_a_checkout_is_one_line(monkeypatch, capsys):
    assert paths.IN_CHECKOUT
    monkeypatch.setattr(reproduce, "IN_CHECKOUT", False)
    assert cli.main(["reproduce", "--quick"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("evtms reproduce: error: no notebooks to run")


def test_progress_bars_are_not_kept_in_executed_notebooks():
    """Carriage-return stderr streams (tqdm) carry rates and times: stripped; other outputs are kept."""
    from evtms.app.reproduce import normalize_executed

    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell("run()")
    cell.outputs = [nbformat.v4.new_output("stream", name="stderr", text="\rGA:  50%| 1/2 [00:01<00:01, 1.5gen/s]"),
                    nbformat.v4.new_output("stream", name="stderr", text="a warning\n"),
                    nbformat.v4.new_output("stream", name="stdout", text="result 1\n")]
    widget = nbformat.v4.new_output("display_data", data={
        "application/vnd.jupyter.widget-view+json": {"model_id": "324f3a2d", "version_major": 2, "version_minor": 0},
        "text/plain": "vehicles:   0%|          | 0/36"})
    cell.outputs.append(widget)  # tqdm.auto draws an ipywidgets bar when ipywidgets is installed: random ids
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {"state": {}}}
    nb.cells = [cell]
    normalize_executed(nb)
    assert [o["text"] for o in nb.cells[0].outputs] == ["a warning\n", "result 1\n"]
    assert "widgets" not in nb.metadata
