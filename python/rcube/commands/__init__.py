"""Subcommands of `rcube`: one module each, with `register(subparsers)`."""

from __future__ import annotations

import argparse
import contextlib
import signal

from ..device import Device

#: The signals that end a command (a terminal's, a supervisor's, a shell's, the kernel's limits):
#: each stops the device through the same path as Ctrl-C. SIGKILL and SIGSTOP cannot be caught:
#: the drives' own watchdogs cut the torque then.
TERMINATING = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT", "SIGUSR1", "SIGUSR2",
                                                 "SIGALRM", "SIGPIPE", "SIGXCPU", "SIGXFSZ") if hasattr(signal, n))


class Signalled(Exception):
    """A terminating signal (`TERMINATING`), raised where a session or a procedure watches for
    signals: it stops it, with its ramps (a session) or at zero torque (homing, the self-test)."""

    def __init__(self, signum: int):
        super().__init__(f"signal {signal.Signals(signum).name}")
        self.signum = signum


class StopOnce:
    """A handler: the first terminating signal raises `Signalled`; those after it (a second
    Ctrl-C during the ramps, a supervisor's SIGTERM) change nothing: the stop goes on, quietly."""

    def __init__(self):
        self.first: int | None = None

    def __call__(self, signum, _frame):
        if self.first is None:
            self.first = signum
            raise Signalled(signum)


@contextlib.contextmanager
def on_terminating_signals(handler, pipe: bool = True):
    """`handler(signum, frame)` for every terminating signal while the block runs, the previous
    handlers back after it. SIGINT stays ignored where the shell started this with it ignored (a
    background job); `pipe=False` keeps SIGPIPE ignored, for a server whose peers may close a
    socket under a write (the write then fails, and the peer is dropped). The library installs
    none: only the CLI."""
    previous = {}
    for sig in TERMINATING:
        if (sig == signal.SIGINT and signal.getsignal(sig) is signal.SIG_IGN) or (sig == signal.SIGPIPE and not pipe):
            continue
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


def add_device_option(sp: argparse.ArgumentParser) -> argparse.ArgumentParser:
    sp.add_argument("--device", metavar="FILE", help="device file (TOML); default: the prototype")
    return sp


def add_twin_start_options(sp: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """How the twin comes up: encoders with an unknown zero, and miswiring (for homing and the
    self-test)."""
    sp.add_argument("--unknown-zero", type=nonneg_int, metavar="SEED",
                    help="the twin's encoders count from an unknown offset drawn from SEED, as incremental encoders do")
    sp.add_argument("--miswire", action="append", metavar="FAULT=N",
                    help="wire the twin wrong: reversed_motor=N, swapped_encoder=N or dead_pot=N, N in 1..3 (repeatable); "
                         "a session then runs the self-test first and is refused (--set startup_checks=waived goes on)")
    return sp


def twin_start(args) -> dict:
    """The Session's `twin` settings for `add_twin_start_options`."""
    twin: dict = {}
    if args.unknown_zero is not None:
        twin["unknown_zero_seed"] = args.unknown_zero
    for spec in args.miswire or ():
        key, eq, n = spec.partition("=")
        if not eq or not n.strip().isdigit():
            raise ValueError(f"--miswire {spec!r}: give FAULT=N, e.g. reversed_motor=2")
        twin.setdefault("wiring", {})[key.strip()] = int(n)
    return twin


class SettingsHelp(argparse.HelpFormatter):
    """Help whose paragraphs wrap, and whose settings list (lines of its own) is kept as laid out."""

    def _fill_text(self, text, width, indent):
        return text if "\n" in text else super()._fill_text(text, width, indent)


def _schema() -> dict:
    """The session schema the help is built from: the prototype's defaults."""
    from .. import schema

    return schema.load(Device.prototype())


def setting_help(path: str) -> str:
    """A session setting's help from the schema: its help, range, unit and the prototype's default."""
    from ..schema import describe, lookup

    s = lookup(_schema(), path)
    if s is None:
        raise KeyError(f"the session schema has no setting {path}")
    return describe(s).replace("%", "%%")


def settings_epilog() -> str:
    """Every session setting `--set` takes, with its help, range, unit and default (the
    prototype's), from the schema."""
    import textwrap

    from ..schema import describe, leaves

    lines = ["session settings (--set KEY=VALUE; defaults for the prototype):"]
    for path, s in leaves(_schema()):
        if path.startswith(("metadata", "schedule", "backend.playback", "backend.twin.hand.")):
            continue
        text = describe(s)
        lines.append(f"  {path}")
        lines.extend(textwrap.wrap(text, 100, initial_indent="      ", subsequent_indent="      "))
    return "\n".join(lines)


def add_settings_option(sp: argparse.ArgumentParser, more: str = "") -> argparse.ArgumentParser:
    """`--set KEY=VALUE`: any session setting by its key path in the schema."""
    sp.add_argument("--set", action="append", metavar="KEY=VALUE",
                    help="set any session setting by its key path (listed below), e.g. --set safety.max_force=3 "
                         "or --set backend.twin.arm.mass=0.3 (repeatable; VALUE as JSON where it parses: "
                         f"numbers, true, null, [1, 2, 3], inf){more}")
    return sp


def settings_option(specs) -> dict:
    """`--set` values as a nested table of session settings."""
    from ..schema import nest, parse_value

    out: dict = {}
    for spec in specs or ():
        key, eq, value = spec.partition("=")
        if not eq or not key.strip():
            raise ValueError(f"--set {spec!r}: give KEY=VALUE, e.g. safety.max_force=3")
        nest(key.strip(), parse_value(value.strip()), out)
    return out


def add_page_options(sp: argparse.ArgumentParser, when: str = "") -> argparse.ArgumentParser:
    """Where a 3D page is served (`rcube view`, `rcube replay --view`)."""
    sp.add_argument("--host", default="127.0.0.1", help=f"{when}the page's address (default 127.0.0.1)")
    sp.add_argument("--port", type=int, default=8080, help=f"{when}the page's port (default 8080; 0: any free one)")
    sp.add_argument("--allow-remote", action="store_true", help=f"{when}allow a --host that is not loopback")
    sp.add_argument("--no-browser", action="store_true", help=f"{when}do not open a browser")
    return sp


def add_bench_runs(sp: argparse.ArgumentParser, module: str) -> argparse.ArgumentParser:
    """A benchmark command of interleaved pairs of loop runs: `rcube.<module>`'s `run` and
    `format_results`, its options, and its output."""
    sp.set_defaults(func=lambda args: _run_bench(args, module))
    sp.add_argument("--seconds", type=float, default=20.0, metavar="S", help="length of each loop run (default 20)")
    sp.add_argument("--pairs", type=positive_int, default=3, metavar="N", help="interleaved pairs of runs (default 3)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    return sp


def _run_bench(args, module: str) -> int:
    import importlib
    import json
    import math

    bench = importlib.import_module(f"rcube.{module}")
    if not (math.isfinite(args.seconds) and args.seconds >= bench.MIN_SECONDS):
        raise ValueError(f"--seconds {args.seconds}: each run must last at least {bench.MIN_SECONDS:g} s")
    r = bench.run(load_device(args), seconds=args.seconds, pairs=args.pairs)
    print(json.dumps(r, indent=2) if args.json else bench.format_results(r))
    return 0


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
