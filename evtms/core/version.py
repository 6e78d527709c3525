"""The package version (read by ``pyproject.toml`` and ``evtms --version``)."""
__version__ = "0.1.0"
