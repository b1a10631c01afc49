"""`rcube selftest`: the potentiometers, each motor against its encoder and halls, gravity
compensation; on the twin, stepped by default. Exits 1 when a check fails, naming the motor or
sensor; the device is then left disabled."""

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
    # `--set selftest.KEY=...` is the self-test's own settings (not a session's).
    own = settings.pop("selftest", {})
    if not isinstance(own, dict):
        from ..schema import refusal

        raise refusal("selftest", own, "must be a table of the self-test's settings, e.g. selftest.pulse_torque=0.04")
    s = Session(load_device(args), twin=twin_start(args), duration=1.0, settings=settings)
    out = s.selftest(realtime=args.realtime, **own)
    r = out["selftest"]
    if args.json:
        print(json.dumps(out, indent=1))
    else:
        for c in r["checks"]:
            print(f"  {'ok  ' if c['passed'] else 'FAIL'}  {c['message']}")
        verdict = "passed" if r["passed"] else "FAILED: the device is left disabled"
        print(f"rcube selftest: {verdict} ({len(r['checks'])} checks, {r['duration_s']:.2f} s)")
    return 0 if r["passed"] else 1


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "selftest", formatter_class=SettingsHelp, epilog=settings_epilog(),
        help="check the wiring: potentiometers, each motor against its encoder and halls, gravity compensation",
        description="With the handle free: the potentiometers' range and noise (amplifiers off), homing if the encoders' "
                    "zero is unknown, small torque pulses on each motor in turn under gravity compensation (its encoder "
                    "must move the way it pushes, in step with its halls), and gravity compensation holding the handle "
                    "still. The first failure stops it with the device disabled and exits 1, naming the motor or sensor. "
                    "On the twin, --miswire reversed_motor=N, swapped_encoder=N or dead_pot=N wires it wrong."))
    add_twin_start_options(sp)
    sp.add_argument("--realtime", action="store_true", help="run in real time (default: stepped on a simulated clock)")
    sp.add_argument("--json", action="store_true", help="print the result as JSON")
    add_settings_option(sp, "; selftest.KEY=VALUE sets the self-test's own settings")
    sp.set_defaults(func=run)
