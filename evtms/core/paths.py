"""Where evtms reads and writes files: resolved from the package, never from the working directory.

evtms is installed in editable mode, so the package folder sits in the repository and the
repository's folders are found next to it:

* :data:`NOTEBOOK_DIR` ``notebooks/`` (the numbered source notebooks),
* :data:`RUNS_DIR` ``papermill_runs/`` (executed copies of the committed run),
* :data:`FIGURES_DIR` ``figures/`` (the committed figures),
* :data:`DATA_DIR` ``data/`` (inputs with provenance).

Notebooks write their figures to :func:`figures_dir` of their ``figures_dir`` parameter:

* ``None`` (the default in every notebook): :data:`SCRATCH_FIGURES_DIR`, a folder in the system's
  temporary directory, so running a notebook in Jupyter or with plain ``papermill`` never
  overwrites the committed figures;
* a relative path such as ``"figures"``: relative to the repository root (not to the caller's
  working directory), so ``-p figures_dir figures`` means the committed ``figures/`` wherever
  papermill is started;
* an absolute path: that folder.

``evtms reproduce`` passes ``"figures"`` (or the absolute ``--out`` folder) and stages the files in
a temporary folder (environment variable :data:`STAGING_ENV`) that it moves into place only when
the notebook has run through.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["PACKAGE_DIR", "REPO_ROOT", "NOTEBOOK_DIR", "RUNS_DIR", "FIGURES_DIR", "DATA_DIR",
           "SCRATCH_FIGURES_DIR", "STAGING_ENV", "figures_dir", "data_file"]

PACKAGE_DIR = Path(__file__).resolve().parent.parent
REPO_ROOT = PACKAGE_DIR.parent
NOTEBOOK_DIR = REPO_ROOT / "notebooks"
RUNS_DIR = REPO_ROOT / "papermill_runs"
FIGURES_DIR = REPO_ROOT / "figures"
DATA_DIR = REPO_ROOT / "data"

#: Default figure folder of an interactive or plain-papermill notebook run.
SCRATCH_FIGURES_DIR = Path(tempfile.gettempdir()) / "evtms-figures"

#: Set by ``evtms reproduce`` in the kernel's environment: the folder figures are staged in.
STAGING_ENV = "EVTMS_FIGURES_STAGING_DIR"


def figures_dir(value: str | os.PathLike | None = None) -> Path:
    """The folder a notebook with parameter ``figures_dir=value`` writes to (created).

    See the module docstring for the rules; under ``evtms reproduce`` the staging folder.
    """
    staging = os.environ.get(STAGING_ENV)
    if staging:
        out = Path(staging)
    elif value is None or str(value) == "":
        out = SCRATCH_FIGURES_DIR
    else:
        out = Path(value)
        if not out.is_absolute():
            out = REPO_ROOT / out
    out.mkdir(parents=True, exist_ok=True)
    return out


def data_file(name: str) -> Path:
    """Path of the data file ``name`` the package reads at run time."""
    return DATA_DIR / name
