"""`rcube bench-teleop`: the teleoperation link's latencies and each stabiliser's largest stable
delay (`rcube.bench_teleop`)."""

from __future__ import annotations

import json
import math

from . import add_device_option, load_device


def run(args) -> int:
    from .. import bench_teleop

    if not (math.isfinite(args.seconds) and args.seconds >= bench_teleop.MIN_SECONDS):
        raise ValueError(f"--seconds {args.seconds}: the latency run must last at least {bench_teleop.MIN_SECONDS:g} s")
    r = bench_teleop.run(load_device(args), seconds=args.seconds)
    print(json.dumps(r, indent=2) if args.json else bench_teleop.format_results(r))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "bench-teleop", help="benchmark the teleoperation link: latencies at 1 kHz, the largest stable delay per stabiliser"))
    sp.add_argument("--seconds", type=float, default=10.0, metavar="S", help="length of the latency run (default 10)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    sp.set_defaults(func=run)
