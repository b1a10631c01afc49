"""Subcommands of `rcube`: one module each, with `register(subparsers)`."""

from __future__ import annotations

import argparse

from ..device import Device


def add_device_option(sp: argparse.ArgumentParser) -> argparse.ArgumentParser:
    sp.add_argument("--device", metavar="FILE", help="device file (TOML); default: the prototype")
    return sp


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1 (argparse reports anything else)."""
    n = int(text)
    if n < 1:
        raise ValueError
    return n


def nonneg_int(text: str) -> int:
    """An argparse type: a whole number of at least 0 (argparse reports anything else)."""
    n = int(text)
    if n < 0:
        raise ValueError
    return n


def load_device(args) -> Device:
    return Device.load(args.device)
