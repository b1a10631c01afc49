"""`rcube teleop`: the device as the master of a MuJoCo slave over Zenoh, each in its own process,
with the link's impairment and stabiliser; one MCAP of both sides and one summary
(docs/TELEOP.md). `--lockstep` runs the same parts in one process on one simulated clock."""

from __future__ import annotations

import json
import math
import os

from . import add_device_option, load_device
from .slave import add_link_options, impairment, mapping_of


def format_summary(s: dict) -> str:
    def f(x, fmt="{:.3f}"):
        return "n/a" if x is None else fmt.format(x)

    em, ed = s["energy_observed_j"], s["energy_dissipated_j"]
    c = s["criterion"]
    lines = [
        f"{'stabiliser':<38} {s['stabiliser']} (delay {s['delay_ms']:g} ms, jitter {s['jitter_ms']:g} ms, loss {s['loss']:g})",
        f"{'pose samples sent / force taken':<38} {s['pose_msgs_sent']} / {s['force_msgs_received']}",
        f"{'one-way latency p99 (ms)':<38} {f(s.get('latency_p99_ms'))} transport, "
        f"{f(s.get('latency_p99_ms_with_impairment'))} with the impairment",
        f"{'max contact force on the probe (N)':<38} {f(s['max_contact_force_n'])}",
        f"{'max force on the hand (N)':<38} {f(s['max_force_on_hand_n'])}",
        f"{'tracking error RMS, free motion (mm)':<38} {f(s['tracking_error_rms_mm'])}",
        f"{'energy observed master / slave (J)':<38} {em['master']:.4f} / {em['slave']:.4f} "
        f"(least {s['energy_observed_min_j']['master']:.4f} / {s['energy_observed_min_j']['slave']:.4f})",
        f"{'energy dissipated master / slave (J)':<38} {ed['master']:.4f} / {ed['slave']:.4f}",
        f"{'watchdog trips':<38} {s['watchdog_trips']}",
        f"{'force < 0.01 N after the slave drops':<38} {f(s['force_zero_after_drop_ms'], '{:.1f} ms')}",
        f"{'oscillation above 5 Hz (N RMS)':<38} {s['oscillation_rms_n']:.3f}",
        f"{'stable':<38} {s['stable']} (energy ≥ −{c['energy_eps_j']} J, oscillation < {c['oscillation_threshold_n']} N "
        f"RMS above {c['above_hz']:g} Hz after {c['after_s']:g} s)",
    ]
    if s.get("recording"):
        lines.append(f"{'recording':<38} {s['recording']}")
    return "\n".join(lines)


def run(args) -> int:
    imp = impairment(args)
    if not (math.isfinite(args.duration) and 0 < args.duration <= 3600):
        raise ValueError(f"--duration {args.duration}: must be a number of s above 0, at most 3600")
    drop = args.drop_slave_after
    if drop is not None and not (math.isfinite(drop) and 0 <= drop < args.duration):
        raise ValueError(f"--drop-slave-after {args.drop_slave_after}: a time in s before the end (--duration {args.duration:g})")
    if args.rate is not None and not (math.isfinite(args.rate) and 1000.0 <= args.rate <= 20_000.0):
        raise ValueError(f"--rate {args.rate}: must be a number of Hz from 1000 to 20000 (the master's servo)")
    if args.lockstep:
        # The lockstep runs its own servo rate and records nothing: options it cannot apply are refused.
        for opt, given in (("--rate", args.rate is not None), ("--record", args.record is not None),
                           ("--overwrite", args.overwrite)):
            if given:
                raise ValueError(f"{opt} does not apply with --lockstep (one process on a simulated clock at its own "
                                 "rate, nothing recorded): leave it out, or run without --lockstep")
    if args.record is not None and os.path.exists(args.record) and not args.overwrite:
        raise ValueError(f"--record {args.record}: the file exists (--overwrite replaces it)")
    if args.scene:
        from ..teleop.slave import load_world
        load_world(args.scene)  # (a missing file is named here, before any process starts)
    if args.lockstep:
        from ..teleop import lockstep
        from ..teleop.slave import load_world

        text, origin = load_world(args.scene)
        r = lockstep.run(load_device(args), hand=args.hand, duration=args.duration, stabiliser=args.stabiliser, world=text,
                         world_name=origin, mapping=mapping_of(args), drop_slave_after=args.drop_slave_after, **imp)
        s = r["summary"]
    else:
        from ..teleop import remote

        load_device(args)  # (checked here: a bad device file is named before any process starts)
        s = remote.run(device_file=args.device, hand=args.hand, duration=args.duration, stabiliser=args.stabiliser, imp=imp,
                       drop_slave_after=args.drop_slave_after, record=args.record, scene=args.scene, scale=args.scale,
                       offset=args.offset, clutch_button=args.clutch_button, rate=args.rate)
    print(json.dumps(s, indent=1) if args.json else format_summary(s), flush=True)
    return 0


def register(sub) -> None:
    sp = sub.add_parser("teleop", help="teleoperate a MuJoCo slave with the device (the twin) over Zenoh",
                        description="Start the device's service (the twin, with a hand script) and a MuJoCo slave, each in "
                                    "its own process, link them over Zenoh on loopback with the given impairment and "
                                    "stabiliser, record both sides to one MCAP file and print one summary (docs/TELEOP.md).")
    sp.add_argument("--slave", choices=["mujoco"], default="mujoco", help="the slave (mujoco)")
    add_device_option(sp)
    sp.add_argument("--hand", default="push", metavar="SCRIPT", help="the twin's hand script (default push)")
    sp.add_argument("--duration", type=float, default=5.0, metavar="S", help="how long (default 5 s)")
    sp.add_argument("--scene", metavar="FILE.xml", help="the slave's MJCF world (default: the table and its objects)")
    sp.add_argument("--drop-slave-after", type=float, metavar="S", help="the slave falls silent after S seconds")
    sp.add_argument("--record", metavar="FILE.mcap", help="where to write the recording (default: a temporary file)")
    sp.add_argument("--overwrite", action="store_true", help="replace the --record file if it exists")
    sp.add_argument("--rate", type=float, metavar="HZ", help="the master's servo rate (default 10000)")
    sp.add_argument("--lockstep", action="store_true", help="run in one process on a simulated clock, deterministic")
    add_link_options(sp)
    sp.add_argument("--json", action="store_true", help="print the summary as JSON")
    sp.set_defaults(func=run)
