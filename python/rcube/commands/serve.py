"""`rcube serve`: a live session (the twin, or a recording played back) exposed on Zenoh under
`rcube/<name>/` with CRTK names and ROS 2 message layouts (docs/SERVICE.md). It runs until
Ctrl-C, SIGTERM or SIGHUP, which stop the device as `rcube run` does, then prints what it sent,
received and refused."""

from __future__ import annotations

import json
import math
import signal
import sys
import time

from . import (
    SettingsHelp,
    add_device_option,
    add_settings_option,
    load_device,
    nonneg_int,
    on_terminating_signals,
    settings_epilog,
    settings_option,
)

# A day at 2 kHz, 5.5 hours at 10 kHz: the runtime's longest session.
MAX_TICKS = 2e8


def _options(args, name: str) -> dict:
    return {
        "name": name,
        "listen": args.listen or ["tcp/127.0.0.1:7447"],
        "connect": args.connect or [],
        "publish_hz": args.publish_hz,
        "allow_remote": args.allow_remote,
        "telemetry": args.telemetry,
        "start_disabled": args.start_disabled,
        "servo_cpu": args.cpu,
        "zenoh_config": args.zenoh_config,
        "senders": args.senders,
        "teleop": _teleop(args),
        "measured_stiffness": _measured(args),
    }


def _measured(args) -> float | None:
    """The cached Z-width's bound at the servo rate, B = 0 (N/m), for the service's info."""
    from .. import zwidth

    z = zwidth.cached(load_device(args), args.velocity)
    return zwidth.bound_at(z, 10_000.0 if args.rate is None else args.rate, 0.0) if z else None


def _teleop(args) -> dict | None:
    """The teleoperation link's settings (`--teleop`), or None."""
    if args.teleop is None:
        return None
    t = {"stabiliser": args.teleop}
    if args.teleop_timeout_ms is not None:
        if not (math.isfinite(args.teleop_timeout_ms) and args.teleop_timeout_ms > 0):
            raise ValueError(f"--teleop-timeout-ms {args.teleop_timeout_ms}: must be a positive number of ms")
        t["timeout"] = args.teleop_timeout_ms * 1e-3
    return t


def format_service(s: dict) -> str:
    rejected = ", ".join(f"{k} {v}" for k, v in s["rejected"].items() if v) or "none"
    lat = s.get("command_latency_ms")
    received = ", ".join(f"{k} {v}" for k, v in s["received"].items()) or "none"
    lines = [
        f"{'messages sent':<42} {s['messages_sent']}",
        f"{'commands received':<42} {s['commands_received']} ({received})",
        f"{'commands applied':<42} {s['commands_applied']}",
        f"{'commands rejected':<42} {s['commands_rejected']} ({rejected})",
        f"{'lease changes':<42} {s['lease_changes']}",
        f"{'watchdog trips':<42} {s['watchdog_trips']}",
    ]
    if lat:
        lines.append(f"{'servo_cf put → torque written (ms)':<42} p50 {lat['p50']:.3f}, p99 {lat['p99']:.3f} "
                     f"({lat['count']} commands)")
    t = s.get("teleop")
    if t:
        d = t["dropped"]
        lines.append(f"{'teleop samples sent / taken':<42} {t['sent']} / {t['taken']} (dropped: malformed {d['malformed']}, "
                     f"stale {d['stale']}, out of order {d['out_of_order']})")
    return "\n".join(lines)


def run(args) -> int:
    # Every terminating signal (Ctrl-C, SIGTERM, SIGHUP, SIGQUIT, ...): noted, the loop below
    # stops the service; a second signal (a supervisor's after Ctrl-C) changes nothing and cannot
    # cut the stop's ramps short.
    signalled: list[int] = []
    with on_terminating_signals(lambda signum, _frame: signalled.append(signum), pipe=False):
        from .. import _native, live
        from ..session import Session
        from .run import format_summary

        dev = load_device(args)
        if not math.isfinite(args.publish_hz):
            raise ValueError(f"--publish-hz {args.publish_hz}: must be a finite number of Hz")
        name = _native.service_name(dev.name) if args.name is None else args.name
        kw = {"keep_telemetry": False, "fifo": not args.no_fifo}
        if args.set:
            kw["settings"] = settings_option(args.set)
        if args.scene:
            kw["scene"] = args.scene
        # (Given as 0, a rate or a duration is refused by the session, not taken as "not given".)
        if args.rate is not None:
            if not (args.rate > 0 and math.isfinite(args.rate)):
                raise ValueError(f"rate {args.rate} Hz: must be a positive number")
            kw["rate"] = args.rate
        if args.velocity:
            kw["velocity"] = args.velocity
        if args.record:
            kw["record"], kw["overwrite"] = args.record, args.overwrite
        if args.cpu is not None:
            kw["cpu"] = args.cpu
        if args.playback:
            if args.hand:
                raise ValueError("--hand does not apply to --playback (the recording's sensors replace the twin)")
            # The recording's own scene, rate and length unless given here.
            s = Session.from_recording(args.playback, dev, **kw)
            if args.duration is not None:
                if not args.duration > 0:
                    raise ValueError(f"duration must be positive, got {args.duration}")
                s.config["duration"] = min(s.config["duration"], args.duration)
        else:
            rate = kw.setdefault("rate", 10_000.0)
            duration = MAX_TICKS / rate if args.duration is None else args.duration
            s = Session(dev, hand=args.hand or "free", duration=duration, **kw)
        rate = s.config["rate"]
        cfg = s.runtime_config(realtime=True)
        cfg.pop("schedule", None)
        svc = live.service(dev, cfg, _options(args, name))
        for w in svc.warnings:
            print(f"rcube serve: warning: {w}", file=sys.stderr, flush=True)
        endpoints = ", ".join(_options(args, name)["listen"])
        print(f"rcube serve: {name} on {endpoints} (zenoh {svc.zid}), scene {s.config['scene']}, "
              f"{'playback of ' + args.playback if args.playback else 'hand ' + s.config['hand']}, {rate:g} Hz, "
              f"publishing at {args.publish_hz:g} Hz, {'DISABLED until enabled' if args.start_disabled else 'ENABLED'}",
              file=sys.stderr, flush=True)
        while not svc.finished() and not signalled:
            time.sleep(0.05)
        signum = signalled[0] if signalled else None
        out = svc.stop()
        for line in out["warnings"]:
            print(f"rcube: {line}", file=sys.stderr)
        summary, service = out["summary"], out["service"]
        how = f"stopped by {signal.Signals(signum).name}" if signum else "the session's duration ran out"
        print(f"rcube serve: {how}: force ramped out, the device disabled; {summary['ticks']} ticks, "
              f"{len(summary['faults'])} faults", file=sys.stderr, flush=True)
        if args.json:
            print(json.dumps({"service": service, "session": summary}, indent=1), flush=True)
        else:
            print(format_service(service) + "\n" + format_summary(summary), flush=True)
        return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "serve", formatter_class=SettingsHelp, epilog=settings_epilog(),
        help="run a live session and expose it on Zenoh (CRTK names, ROS 2 layouts)",
        description="Run the servo loop live on the digital twin (or a recording played back) and expose it on "
                    "Zenoh under rcube/NAME/: the state at --publish-hz, commands under a lease, queries for the "
                    "device's info and model (docs/SERVICE.md). Listens on loopback only unless --allow-remote. "
                    "Ctrl-C, SIGTERM or SIGHUP stop the device as `rcube run` does; the summary then says what "
                    "was sent, received and refused."))
    sp.add_argument("--scene", metavar="NAME|FILE.toml", help="the scene at the start (default free)")
    sp.add_argument("--hand", metavar="SCRIPT", help="the twin's hand script, with press=B@FROM-TO for buttons (default free)")
    sp.add_argument("--playback", metavar="FILE.mcap", help="play a recording back through the loop instead of the twin")
    sp.add_argument("--name", help="the service's name (default: the device file's name, lower case with dashes)")
    sp.add_argument("--publish-hz", type=float, default=1000.0, metavar="HZ", help="state publish rate (default 1000)")
    sp.add_argument("--listen", action="append", metavar="ENDPOINT",
                    help="where to listen (default tcp/127.0.0.1:7447; repeatable)")
    sp.add_argument("--connect", action="append", metavar="ENDPOINT", help="also connect to this endpoint (a router)")
    sp.add_argument("--allow-remote", action="store_true",
                    help="allow an endpoint that is not loopback (prints a warning: set TLS and access control)")
    sp.add_argument("--zenoh-config", metavar="FILE.json5", help="a Zenoh configuration to start from (TLS, access control)")
    sp.add_argument("--senders", choices=["named", "authenticated"], default="named",
                    help="how a command's sender is known: by the name it gives (default; loopback only), or by its "
                         "key rcube/NAME/from/PRINCIPAL/..., which the --zenoh-config's access control binds to "
                         "an authenticated user or certificate (docs/SERVICE.md)")
    sp.add_argument("--start-disabled", action="store_true", help="start DISABLED (zero torque) until a client enables it")
    sp.add_argument("--telemetry", action="store_true", help="also publish every tick, in batches, on rcube/NAME/telemetry")
    sp.add_argument("--rate", type=float, metavar="HZ", help="servo rate (default 10000)")
    sp.add_argument("--duration", type=float, metavar="S", help="stop after this long (default: the runtime's longest session)")
    sp.add_argument("--velocity", metavar="SPEC",
                    help="the joint velocity estimator, as rcube run takes it (default the device's)")
    sp.add_argument("--record", metavar="FILE.mcap", help="record every tick to an MCAP file")
    sp.add_argument("--overwrite", action="store_true", help="replace the --record file when it exists")
    sp.add_argument("--cpu", type=nonneg_int, metavar="N", help="pin the servo thread to CPU N (Zenoh's threads stay off it)")
    sp.add_argument("--no-fifo", action="store_true", help="do not ask for SCHED_FIFO")
    sp.add_argument("--teleop", choices=["tdpa", "wave", "none"], metavar="STABILISER",
                    help="run a teleoperation link's master port (teleop/master, teleop/slave) with this stabiliser: "
                         "tdpa, wave or none (docs/TELEOP.md)")
    sp.add_argument("--teleop-timeout-ms", type=float, metavar="MS",
                    help="the link's staleness threshold and watchdog timeout (default 20 ms; more than the link's delay)")
    sp.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")
    add_settings_option(sp)
    sp.set_defaults(func=run)
