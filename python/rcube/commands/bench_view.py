"""`rcube bench-view`: the 3D view's update rate, the browser's frame rate, and the servo loop with
and without a viewer (make bench)."""

import json

from . import add_device_option, load_device, positive_int


def run(args) -> int:
    from ..bench_view import format_results
    from ..bench_view import run as run_bench

    r = run_bench(load_device(args), seconds=args.seconds, pairs=args.pairs)
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-view", help="the 3D view's rates, and the servo loop with and without a viewer (make bench)"))
    sp.add_argument("--seconds", type=float, default=20.0, metavar="S", help="length of each loop run (default 20)")
    sp.add_argument("--pairs", type=positive_int, default=3, metavar="N", help="interleaved pairs of runs (default 3)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    sp.set_defaults(func=run)
