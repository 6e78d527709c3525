"""Where evtms reads and writes files: resolved from the package, never from the working directory.

Three kinds of files:

* **Package data**, read at run time (the WLTC cycle, the WHR rule behind ``auto``, the
  paper-calibrated parameter set): shipped inside the package in ``evtms/data/`` and read
  through :func:`data_file` (``importlib.resources``), so a checkout and an installed wheel
  find them alike.
* **Campaign outputs** (``evtms map``, ``evtms gsa``, ``evtms calibrate``): written to the
  folder the caller names, by default :func:`user_data_dir` (``$XDG_DATA_HOME/evtms`` or
  ``~/.local/share/evtms``), never into the installed package.
* **The repository's folders**, present in a checkout only (:data:`IN_CHECKOUT`), next to
  the package folder:

  * :data:`NOTEBOOK_DIR` ``notebooks/`` (the numbered source notebooks),
  * :data:`RUNS_DIR` ``papermill_runs/`` (executed copies of the committed run),
  * :data:`FIGURES_DIR` ``figures/`` (the committed figures),
  * :data:`DATA_DIR` ``data/`` (the stored campaign results with provenance, ``data/README.md``).

  The notebooks and ``evtms reproduce`` pass these folders explicitly.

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
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

__all__ = ["PACKAGE_DIR", "REPO_ROOT", "NOTEBOOK_DIR", "RUNS_DIR", "FIGURES_DIR", "DATA_DIR",
           "IN_CHECKOUT", "SCRATCH_FIGURES_DIR", "STAGING_ENV", "QUICK_FIGURES_ENV", "QUICK_OUT_DIR", "figures_dir", "data_file", "user_data_dir",
           "home_dir", "xdg_dir"]

#: The package folder ``evtms/``.
PACKAGE_DIR = Path(__file__).resolve().parent.parent
#: The folder above the package: the repository root in a checkout (``site-packages`` when installed).
REPO_ROOT = PACKAGE_DIR.parent
NOTEBOOK_DIR = REPO_ROOT / "notebooks"
RUNS_DIR = REPO_ROOT / "papermill_runs"
FIGURES_DIR = REPO_ROOT / "figures"
DATA_DIR = REPO_ROOT / "data"
#: The package sits in a checkout of the repository (its notebooks and ``data/`` are next to it).
IN_CHECKOUT = (REPO_ROOT / "pyproject.toml").is_file() and NOTEBOOK_DIR.is_dir() and (DATA_DIR / "README.md").is_file()

#: Default figure folder of an interactive or plain-papermill notebook run.
SCRATCH_FIGURES_DIR = Path(tempfile.gettempdir()) / "evtms-figures"

#: Set by ``evtms reproduce`` in the kernel's environment: the folder figures are staged in.
STAGING_ENV = "EVTMS_FIGURES_STAGING_DIR"

#: Set by ``evtms reproduce --quick`` in the kernel's environment: figures are drafts (a low-resolution PNG only).
QUICK_FIGURES_ENV = "EVTMS_QUICK_FIGURES"

#: Default output root of ``evtms reproduce --quick`` (never the repository's committed ``figures/`` and
#: ``papermill_runs/``).
QUICK_OUT_DIR = Path(tempfile.gettempdir()) / "evtms-quick"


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


def data_file(name: str) -> Traversable:
    """The package data file ``name`` (``evtms/data/<name>``), read with ``.read_text()`` or ``.open()``.

    Found through :mod:`importlib.resources`, so it works wherever the package is installed.
    """
    return resources.files("evtms").joinpath("data", name)


def home_dir() -> str:
    """The user's home folder: ``$HOME`` when it is an absolute path, else the password database's entry."""
    home = os.environ.get("HOME", "")
    if os.path.isabs(home):
        return home
    import pwd

    return pwd.getpwuid(os.getuid()).pw_dir


def xdg_dir(variable: str, *default: str) -> str:
    """An XDG base folder: ``$variable`` when it is an absolute path (the XDG rule: relative ones are ignored),
    else ``home_dir()/<default>``."""
    value = os.environ.get(variable, "")
    return value if os.path.isabs(value) else os.path.join(home_dir(), *default)


def user_data_dir() -> Path:
    """Default folder of campaign outputs: ``$XDG_DATA_HOME/evtms``, else ``~/.local/share/evtms`` (not created)."""
    return Path(xdg_dir("XDG_DATA_HOME", ".local", "share")) / "evtms"
