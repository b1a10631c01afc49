"""`rcube bench`: throughput of the batched model, side by side with MuJoCo (run by `make bench`)."""

import json
import sys

from . import add_device_option, load_device, positive_int


def run(args) -> int:
    from ..bench import format_results, mujoco_run, side_by_side
    from ..bench import run as run_bench

    dev = load_device(args)
    r = run_bench(dev, n=args.states)
    if not args.no_mujoco:
        print("bench: MuJoCo side by side ...", file=sys.stderr, flush=True)
        r["side_by_side"] = side_by_side(dev, r, mujoco_run(dev, n=args.mujoco_states))
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser("bench", help="throughput of the batched model, side by side with MuJoCo (make bench)"))
    sp.add_argument("--states", type=positive_int, default=200_000, metavar="N", help="states per call (default 200000)")
    sp.add_argument("--mujoco-states", type=positive_int, default=20_000, metavar="N",
                    help="states for the MuJoCo (and Pinocchio) loops (default 20000)")
    sp.add_argument("--no-mujoco", action="store_true", help="rcube's figures only")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    sp.set_defaults(func=run)
