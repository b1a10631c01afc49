"""`rcube bench-service`: the service's latencies and its effect on the servo loop (make bench)."""

import json

from . import add_bench_runs, add_device_option, load_device


def run(args) -> int:
    from ..bench_service import format_results
    from ..bench_service import run as run_bench

    r = run_bench(load_device(args), seconds=args.seconds, pairs=args.pairs)
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-service", help="the service's latencies, and the servo loop with and without it (make bench)"))
    add_bench_runs(sp)
    sp.set_defaults(func=run)
