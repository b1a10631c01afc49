"""`rcube run`: a haptic session on the digital twin (or a recording played back through the
loop), in real time by default; prints its summary."""

from __future__ import annotations

import json
import signal
import sys

from . import (
    SettingsHelp,
    StopOnce,
    add_device_option,
    add_settings_option,
    add_twin_start_options,
    load_device,
    nonneg_int,
    on_terminating_signals,
    setting_help,
    settings_epilog,
    settings_option,
    twin_start,
)


def _kwargs(args) -> dict:
    """Session arguments from the options given (None: not given)."""
    kw = {}
    for k in ("scene", "hand", "rate", "duration", "stiffness", "damping", "velocity"):
        if getattr(args, k) is not None:
            kw[k] = getattr(args, k)
    if args.anchor is not None:
        kw["anchor"] = args.anchor
    if args.no_gravity_compensation:
        kw["gravity_compensation"] = False
    if args.feedforward:
        kw["feedforward"] = True
    if args.no_friction:
        kw["friction"] = False
    if args.refuse_nonpassive:
        kw["refuse_nonpassive"] = True
    safety = {k: getattr(args, k) for k in ("max_force", "max_torque", "max_velocity") if getattr(args, k) is not None}
    if safety:
        kw["safety"] = safety
    if args.fault:
        kw["faults"] = args.fault
    if args.record is not None:
        kw["record"] = args.record
    if args.overwrite:
        kw["overwrite"] = True
    kw["fifo"] = not args.no_fifo
    kw["latency_qos"] = not args.no_latency_qos
    if args.overrun is not None:
        kw["overrun"] = args.overrun
    if args.cpu is not None:
        kw["cpu"] = args.cpu
    if args.spin_us is not None:
        kw["spin_us"] = args.spin_us
    twin = twin_start(args)
    if twin:
        kw["twin"] = twin
    if args.no_home:
        kw["home"] = False
    if args.set:
        kw["settings"] = settings_option(args.set)
    kw["keep_telemetry"] = False
    return kw


def format_summary(s: dict) -> str:
    from ..report.session import summary_rows

    lines = [f"{label:<42} {value}" for label, value in summary_rows(s)]
    if s.get("playback"):
        p = s["playback"]
        diff = p["max_abs_torque_diff_nm"]
        lines.append(f"{'playback: identical to the recording':<42} {p['identical']} "
                     f"(torques equal: {p['torques_equal']}, max difference "
                     f"{'-' if diff is None else f'{diff:.3g}'} N·m over {p['ticks_compared']} ticks)")
        for problem in p["problems"]:
            lines.append(f"{'playback: the recording':<42} {problem}")
    if s.get("recorded"):
        failed = f" (failed: {s['recording_error']}; the ticks before the failure are kept)" if s.get("recording_error") else ""
        lines.append(f"{'recording':<42} {s['recorded']}{failed}")
    return "\n".join(lines)


def run(args) -> int:
    with on_terminating_signals(StopOnce()):
        return _run(args)


def _run(args) -> int:
    from ..session import Session

    dev = load_device(args)
    kw = _kwargs(args)
    if args.playback:
        if "hand" in kw:
            raise ValueError("--hand does not apply to --playback (the recording's sensors replace the twin)")
        s = Session.from_recording(args.playback, dev, **kw)
    else:
        s = Session(dev, **kw)
    if args.measured_zwidth:
        from ..zwidth import measured

        z = measured(dev, s.config["rate"], kw.get("velocity"))
        if z is None:
            raise ValueError(f"--measured-zwidth: no Z-width of {dev.name} is cached at {s.config['rate']:g} Hz for "
                             f"this velocity estimator: run rcube zwidth first")
        s = (Session.from_recording(args.playback, dev, **kw, zwidth=z) if args.playback
             else Session(dev, **kw, zwidth=z))
    c = s.config
    mode = "stepped (simulated clock)" if args.stepped else "real time"
    src = f"playback of {args.playback}" if args.playback else f"hand {c['hand']}"
    print(f"rcube run: scene {c['scene']}, {src}, {c['rate']:g} Hz, {c['duration']:g} s, {mode}"
          + (f", recording to {c['record']}" if "record" in c else ""), file=sys.stderr, flush=True)
    summary = s.run(realtime=not args.stepped)
    n = len(summary["faults"])
    print(f"rcube run: {summary['ticks']} ticks in {summary['wall_time_s']:.2f} s, {n} fault{'s' * (n != 1)}",
          file=sys.stderr, flush=True)
    print(json.dumps(summary, indent=1) if args.json else format_summary(summary), flush=True)
    if summary.get("interrupted"):
        signum = getattr(s.interrupt, "signum", signal.SIGINT)
        print(f"rcube run: stopped by {signal.Signals(signum).name} at {summary['stopped_at_s']:.3f} s: force ramped out, "
              "the device disabled, the recording finished", file=sys.stderr, flush=True)
        return 128 + signum
    if summary.get("recording_error"):
        print(f"rcube run: the recording failed ({summary['recording_error']}); {c['record']} holds the ticks "
              "written before the failure", file=sys.stderr, flush=True)
        return 1
    return 0


def register(sub) -> None:
    from ..session import FIELDS, HANDS, INJECTABLE, OVERRUN, SHIPPED_SCENES

    faults = " | ".join(f"{k}:" + ",".join(f"{p}={p.upper()}" for p in v) for k, v in INJECTABLE.items())
    sp = add_device_option(sub.add_parser(
        "run", formatter_class=SettingsHelp, epilog=settings_epilog(),
        help="run a haptic session on the digital twin (real time by default) and print its summary",
        description="Run the servo loop on the digital twin with a scene (force field) and a scripted hand, "
                    "or play a recording back through the loop. A run that finishes exits 0 even when the "
                    "safety layer raised faults: they are listed in the summary. A recording that fails (a full "
                    "disk) exits 1 after the summary, and keeps the ticks written before the failure."))
    sp.add_argument("--scene", metavar="NAME|FILE.toml",
                    help=f"{', '.join(FIELDS)} (force fields; default free), a shipped scene ({', '.join(SHIPPED_SCENES)}) "
                         "or a scene file FILE.toml (docs/SCENES.md)")
    sp.add_argument("--measured-zwidth", action="store_true",
                    help="report the Z-width rcube zwidth cached for this device beside the passivity bound "
                         "(refused when none is cached at the rate)")
    sp.add_argument("--refuse-nonpassive", action="store_true",
                    help="refuse (exit 2) a scene that breaks the passivity condition at the rate (default: warn)")
    sp.add_argument("--hand", metavar="SCRIPT",
                    help=f"{', '.join(HANDS)} (default free), with parameters as NAME:key=value,... "
                         "(e.g. push:depth=0.015,hold=2, sine:axis=z,amplitude=0.01,freq=2), or a CSV file t,x,y,z (s, m)")
    sp.add_argument("--rate", type=float, metavar="HZ", help=setting_help("servo.rate_hz"))
    sp.add_argument("--duration", type=float, metavar="S", help=setting_help("duration"))
    sp.add_argument("--velocity", metavar="SPEC",
                    help="the joint velocity estimator: filtered, foaw, tracker or levant, with parameters as "
                         "NAME:key=value,... (e.g. tracker:bandwidth_hz=120; default the device file's, else filtered)")
    sp.add_argument("--record", metavar="FILE.mcap", help="record every tick to an MCAP file (not over an existing one)")
    sp.add_argument("--overwrite", action="store_true", help="replace the --record file when it exists")
    sp.add_argument("--playback", metavar="FILE.mcap",
                    help="play a recording back through the loop instead of the twin, under its recorded settings "
                         "(options given here override them)")
    sp.add_argument("--json", action="store_true", help="print only the summary, as one JSON object, on stdout")
    sp.add_argument("--stepped", action="store_true", help="run on a simulated clock (deterministic, no timing)")
    sp.add_argument("--no-fifo", action="store_true", help="do not ask for SCHED_FIFO (stay SCHED_OTHER)")
    sp.add_argument("--no-latency-qos", action="store_true",
                    help="do not ask the kernel for zero CPU wake-up latency (/dev/cpu_dma_latency)")
    sp.add_argument("--overrun", choices=OVERRUN,
                    help="after a stall past the next release point: go on from the latest one, counting "
                         "those passed over (skip, default), or run every tick late (catch-up)")
    sp.add_argument("--cpu", type=nonneg_int, metavar="N", help="pin the servo thread to CPU N")
    sp.add_argument("--spin-us", type=float, metavar="US",
                    help="spin for the last part of each wait, in µs (realtime.spin, s: "
                         + setting_help("realtime.spin") + "; at most 70 %% of the period)")
    sp.add_argument("--stiffness", type=float, metavar="N/M", help=setting_help("stiffness") + " (spring: 200)")
    sp.add_argument("--damping", type=float, metavar="NS/M", help=setting_help("damping") + " (spring: 2, damping: 5)")
    sp.add_argument("--anchor", type=float, nargs=3, metavar=("X", "Y", "Z"), help=setting_help("anchor"))
    sp.add_argument("--no-gravity-compensation", action="store_true", help="leave gravity uncompensated")
    sp.add_argument("--feedforward", action="store_true", help="add the model's M θ̈ + h of the measured motion")
    sp.add_argument("--no-friction", action="store_true", help="a frictionless twin")
    sp.add_argument("--max-force", type=float, metavar="N", help=setting_help("safety.max_force"))
    sp.add_argument("--max-torque", type=float, metavar="NM",
                    help=setting_help("safety.max_torque") + " (the prototype's; the motors' peak where the device file "
                         "has a [thermal] table, derated as the windings heat, else their continuous rating)")
    sp.add_argument("--max-velocity", type=float, metavar="M/S", help=setting_help("safety.max_velocity"))
    sp.add_argument("--fault", action="append", metavar="SPEC",
                    help=f"inject a twin fault: {faults} (repeatable)")
    add_twin_start_options(sp)
    sp.add_argument("--no-home", action="store_true",
                    help="do not home a device whose encoders' zero is unknown (it then gets no torque at all)")
    add_settings_option(sp)
    sp.set_defaults(func=run)
