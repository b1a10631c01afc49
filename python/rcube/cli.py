"""The `rcube` command. Each subcommand lives in `rcube/commands/<name>.py`, which defines
`register(subparsers)`; this module finds them all."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from . import commands
from .extras import MissingExtra


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rcube", description="The R-CUBE haptic device: model, analyses, runtime.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not mod.name.startswith("_"):
            importlib.import_module(f"{commands.__name__}.{mod.name}").register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except MissingExtra as e:
        print(f"rcube: error: {e}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as e:
        print(f"rcube: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
