"""`rcube bench`: throughput of the batched model (run by `make bench`)."""

import json

from . import add_device_option, load_device


def run(args) -> int:
    from ..bench import format_results, run as run_bench

    r = run_bench(load_device(args), n=args.states)
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser("bench", help="throughput of the batched model (make bench)"))
    sp.add_argument("--states", type=int, default=200_000, metavar="N", help="states per call (default 200000)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    sp.set_defaults(func=run)
