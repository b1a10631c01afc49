"""The optional parts of rcube: a plain `pip install rcube` brings numpy only (the model, the
device summary, sessions on the twin); the rest comes with an extra. `require` imports an
optional module or raises `MissingExtra`, whose one-line message names the `pip install` to
run; the command line prints it instead of a traceback."""

from __future__ import annotations

import importlib

#: Top-level module -> (the PyPI package that provides it, the rcube extra that installs it).
EXTRAS = {
    "mujoco": ("mujoco", "mujoco"),
    "matplotlib": ("matplotlib", "report"),
    "mcap": ("mcap", "report"),
    "zenoh": ("eclipse-zenoh", "network"),
    "viser": ("viser", "view"),
}


class MissingExtra(ImportError):
    """An optional dependency is not installed: the message says which extra brings it."""


def require(module: str, needed_by: str, extra: str | None = None):
    """`module` imported, or MissingExtra saying that `needed_by` needs it and which extra to
    install (`extra` overrides the module's usual one)."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        package, usual = EXTRAS[module.split(".")[0]]
        raise MissingExtra(f"{needed_by} needs {package}, which is not installed: pip install 'rcube[{extra or usual}]'") from e
