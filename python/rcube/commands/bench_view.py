"""`rcube bench-view`: the 3D view's update rate, the browser's frame rate, and the servo loop with
and without a viewer (make bench)."""

import json

from . import add_bench_runs, add_device_option, load_device


def run(args) -> int:
    from ..bench_view import format_results
    from ..bench_view import run as run_bench

    r = run_bench(load_device(args), seconds=args.seconds, pairs=args.pairs)
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-view", help="the 3D view's rates, and the servo loop with and without a viewer (make bench)"))
    add_bench_runs(sp)
    sp.set_defaults(func=run)
