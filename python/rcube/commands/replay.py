"""`rcube replay`: plot a recorded session (position, force, torque and timing over time)."""

from __future__ import annotations

import sys

from . import add_device_option, load_device


def run(args) -> int:
    from ..report.session import plot_recording
    from ..session import read_recording

    dev = load_device(args)
    print(f"rcube replay: reading {args.file}", file=sys.stderr, flush=True)
    torn = read_recording(args.file, telemetry=False).torn
    if torn:
        print(f"rcube replay: {args.file} is torn: {torn}", file=sys.stderr, flush=True)
    files = plot_recording(args.file, args.out, device=dev)
    for f in files:
        print(f)
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "replay", help="plot a recorded session (PNG: position, force, torque, timing over time)",
        description="Plot an rcube MCAP recording. To play a recording back through the servo loop, "
                    "use `rcube run --playback FILE.mcap`."))
    sp.add_argument("file", metavar="FILE.mcap", help="a recording written by rcube run --record")
    sp.add_argument("--out", metavar="PNG", help="the image to write (default: FILE.png beside the recording)")
    sp.set_defaults(func=run)
