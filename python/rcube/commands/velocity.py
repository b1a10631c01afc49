"""`rcube velocity`: the joint velocity estimators compared on the twin (lag at 10 and 50 Hz, the
spring push's force ripple, noise in motion and at rest, cost per sample), or over a recording's
angles (`--recording`)."""

from __future__ import annotations

import json

from . import add_device_option, load_device

COLUMNS = (("velocity", "estimator", "{}"), ("phase_10hz_deg", "phase 10 Hz (°)", "{:.2f}"),
           ("gain_10hz", "gain", "{:.3f}"), ("phase_50hz_deg", "phase 50 Hz (°)", "{:.2f}"), ("gain_50hz", "gain", "{:.3f}"),
           ("force_ripple_rms_n", "ripple (N)", "{:.4f}"), ("motion_noise_mm_s", "motion (mm/s)", "{:.2f}"),
           ("rest_noise_mm_s", "rest (mm/s)", "{:.3f}"), ("cost_ns", "cost (ns)", "{:.0f}"))
RECORDED = (("velocity", "estimator", "{}"), ("motion_noise_mm_s", "motion (mm/s)", "{:.2f}"), ("lag_ms", "lag (ms)", "{:.2f}"),
            ("ticks_moving", "ticks moving", "{}"))


def table(rows, columns) -> str:
    cells = [[h for _, h, _ in columns]] + [["–" if r.get(k) is None else f.format(r[k]) for k, _, f in columns] for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(columns))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(row, widths)) for row in cells)


def run(args) -> int:
    from .. import velocity

    dev = load_device(args)
    specs = [velocity.parse(s) for s in args.velocity] if args.velocity else None
    if args.recording:
        rows = velocity.recorded(args.recording, specs, dev)
        cols = RECORDED
    else:
        if not (args.duration > 0):
            raise ValueError(f"duration {args.duration} s: must be above zero")
        rows = velocity.compare(dev, specs, duration=args.duration)
        for r in rows:
            r.pop("spec", None)
        cols = COLUMNS
    print(json.dumps(rows, indent=2) if args.json else table(rows, cols))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "velocity", help="compare the joint velocity estimators: lag, force ripple, noise, cost",
        description="Each estimator on the twin: its phase and gain on a 2 mm sine at 10 Hz and a 0.2 mm sine at 50 Hz "
                    "(through the encoder's quantiser), the spring push's force_ripple_rms_n, the high-frequency part of "
                    "the handle speed in motion, the speed read at rest, and the cost per sample; or, with --recording, "
                    "each estimator over a recording's angles."))
    sp.add_argument("--velocity", action="append", metavar="SPEC",
                    help="an estimator to compare, as rcube run --velocity takes it (repeatable; default: the candidates)")
    sp.add_argument("--recording", metavar="FILE.mcap", help="compare over a recording's angles instead of on the twin")
    sp.add_argument("--duration", type=float, default=10.0, metavar="S", help="the spring push's length (default 10 s)")
    sp.add_argument("--json", action="store_true", help="print the rows as JSON")
    sp.set_defaults(func=run)
