"""`rcube home`: find the encoders' zero (each crank against its stops at low torque, or at its
index pulse) on the twin, stepped by default; prints how, how long, and on the twin how far
from the truth."""

from __future__ import annotations

import json

from . import (
    SettingsHelp,
    StopOnce,
    add_device_option,
    add_settings_option,
    add_twin_start_options,
    load_device,
    on_terminating_signals,
    settings_epilog,
    settings_option,
    twin_start,
)


def run(args) -> int:
    with on_terminating_signals(StopOnce()):
        return _run(args)


def _run(args) -> int:
    # A terminating signal stops the procedure at zero torque, the device disabled (its report
    # says interrupted), as Ctrl-C does.
    from ..session import Session

    settings = settings_option(args.set)
    s = Session(load_device(args), twin=twin_start(args), duration=1.0, settings=settings)
    # `--set homing.KEY=...` is the homing's own settings (the session's `homing`).
    out = s.home(realtime=args.realtime, **settings.get("homing", {}))
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    h = out["homing"]
    if h is None:
        print("rcube home: the encoders' zero is already known (a twin without --unknown-zero): nothing to home")
        return 0
    print(f"rcube home: homed at the {h['method']} in {h['duration_s']:.2f} s (twin, "
          f"{'real time' if args.realtime else 'stepped'})")
    print(f"  zero (raw counts)     {h['zero_counts']}")
    if h["span_deg"]:
        print(f"  span between stops    {', '.join(f'{x:.2f}°' for x in h['span_deg'])} "
              f"(joint range {', '.join(f'{x:.2f}°' for x in h['expected_span_deg'])})")
    print(f"  hall transitions      {h['hall_transitions']}, worst {h['hall_worst_states']:.3f} states from a state's edge")
    print(f"  error against the twin's true zero: {out['zero_error_counts']} counts")
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "home", formatter_class=SettingsHelp, epilog=settings_epilog(),
        help="home the device: find each crank's zero at its stops (or its index pulse)",
        description="Drive each crank slowly at low torque against its joint stops (or to its encoder's index pulse "
                    "where the device file declares one), check the span and the hall transitions, set the encoders' "
                    "zero and bring the cranks to the centre. On the twin, --unknown-zero SEED gives it an unknown "
                    "encoder offset to find. A fault exits 2 with a message naming the motor; the device is left disabled."))
    add_twin_start_options(sp)
    sp.add_argument("--realtime", action="store_true", help="run in real time (default: stepped on a simulated clock)")
    sp.add_argument("--json", action="store_true", help="print the result as JSON")
    add_settings_option(sp)
    sp.set_defaults(func=run)
