"""`rcube replay`: plot a recorded session (position, force, torque and timing over time), or
with --view play it in the browser's 3D page with a timeline."""

from __future__ import annotations

import sys

from . import add_device_option, add_page_options, load_device


def run(args) -> int:
    from ..extras import require
    from ..report.session import plot_recording
    from ..session import read_recording

    dev = load_device(args)
    if args.view:
        return _view(args, dev)
    require("matplotlib", "plotting a recording")   # before reading: the plots need it
    print(f"rcube replay: reading {args.file}", file=sys.stderr, flush=True)
    torn = read_recording(args.file, telemetry=False).torn
    if torn:
        print(f"rcube replay: {args.file} is torn: {torn}", file=sys.stderr, flush=True)
    files = plot_recording(args.file, args.out, device=dev)
    for f in files:
        print(f)
    return 0


def _view(args, dev) -> int:
    from .. import view
    from ..session import read_recording

    rec = read_recording(args.file)
    if rec.torn:
        print(f"rcube replay: {args.file} is torn: {rec.torn}", file=sys.stderr, flush=True)
    server = view.pages.start("rcube replay", args.host, args.port, args.allow_remote)
    page = None
    try:
        page = view.ReplayView(server, dev, rec, float(rec.config.get("max_force", 10.0))).start()
        view.serve_page(server, f"replay of {args.file}", not args.no_browser)
        return 0
    finally:
        if page is not None:
            page.stop()
        view.pages.stop(server)


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "replay", help="plot a recorded session (PNG: position, force, torque, timing over time)",
        description="Plot an rcube MCAP recording. To play a recording back through the servo loop, "
                    "use `rcube run --playback FILE.mcap`."))
    sp.add_argument("file", metavar="FILE.mcap", help="a recording written by rcube run --record")
    sp.add_argument("--out", metavar="PNG", help="the image to write (default: FILE.png beside the recording)")
    sp.add_argument("--view", action="store_true", help="play it in the browser's 3D page: a timeline to scrub, play, speed")
    add_page_options(sp, "with --view: ")
    sp.set_defaults(func=run)
