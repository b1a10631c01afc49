"""`rcube slave mujoco`: a teleoperation slave, a MuJoCo world with a probe that tracks a master's
handle over Zenoh (`rcube serve --teleop` on the master's side; docs/TELEOP.md)."""

from __future__ import annotations

import json
import math
import sys
import threading

from . import add_device_option, load_device, on_terminating_signals


def _ms(name: str, v: float, hi: float = 10_000.0) -> float:
    if not (math.isfinite(v) and 0 <= v <= hi):
        raise ValueError(f"{name} {v}: must be a number of ms from 0 to {hi:g}")
    return v * 1e-3


def impairment(args) -> dict:
    """The link's impairment from the options, checked (s, probability)."""
    if not (math.isfinite(args.loss) and 0 <= args.loss < 1):
        raise ValueError(f"--loss {args.loss}: a probability from 0 to below 1")
    if not 0 <= args.seed < 2**64:
        raise ValueError(f"--seed {args.seed}: a whole number from 0 to 2^64 − 1")
    return {"delay": _ms("--delay-ms", args.delay_ms), "jitter": _ms("--jitter-ms", args.jitter_ms), "loss": args.loss,
            "reorder": args.reorder, "seed": args.seed}


def add_link_options(sp) -> None:
    sp.add_argument("--delay-ms", type=float, default=0.0, metavar="D", help="one-way delay added each way (ms, default 0)")
    sp.add_argument("--jitter-ms", type=float, default=0.0, metavar="J", help="a uniform 0..J added to each delay (ms)")
    sp.add_argument("--loss", type=float, default=0.0, metavar="P", help="probability that a message is lost (default 0)")
    sp.add_argument("--reorder", action="store_true", help="let jitter deliver a message before an earlier one")
    sp.add_argument("--seed", type=int, default=0, help="the impairment's seed (default 0)")
    sp.add_argument("--stabiliser", choices=["tdpa", "wave", "none"], default="tdpa", help="the stabiliser (default tdpa)")
    sp.add_argument("--scale", type=float, default=1.0, help="workspace scale, slave over master (default 1)")
    sp.add_argument("--offset", type=float, nargs=3, metavar=("X", "Y", "Z"),
                    help="where the master's workspace centre maps to in the slave's world (m; default 4 mm above the table)")
    sp.add_argument("--clutch-button", type=int, default=1, metavar="B",
                    help="the handle button that clutches (0: none; default 1)")


def mapping_of(args):
    """The mapping the link options give (`--scale`, `--offset`, `--clutch-button`)."""
    from ..teleop.slave import Mapping
    from ..teleop.world import DEFAULT_ORIGIN

    return Mapping(scale=args.scale, origin=tuple(args.offset) if args.offset else DEFAULT_ORIGIN,
                   clutch_button=args.clutch_button)


def build_slave(args, dev, timeout: float):
    from ..teleop.slave import Slave, load_world

    text, origin = load_world(args.scene)
    mapping = mapping_of(args)
    return Slave(dev.to_world(dev.workspace_center), world=text, mapping=mapping, stabiliser=args.stabiliser,
                 timeout=timeout, origin_name=origin)


def check_endpoint(ep: str, allow_remote: bool, role: str = "listen") -> None:
    """An endpoint to listen on or connect to, parsed by the runtime (tcp/ADDRESS:PORT or tls/, the
    address an IP address or localhost, never a host name): on loopback unless allowed otherwise."""
    from .. import _native

    warning = _native.check_endpoint(ep, role, allow_remote)
    if warning:
        print(f"rcube slave: warning: {warning}", file=sys.stderr, flush=True)


def run(args) -> int:
    from .. import _native
    from ..teleop.process import run_slave
    from ..teleop.slave import LINK

    dev = load_device(args)
    imp = impairment(args)
    check_endpoint(args.listen, args.allow_remote)
    for ep in args.connect or ():
        check_endpoint(ep, args.allow_remote, "connect")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration {args.duration}: must be a positive number of s")
    timeout = imp["delay"] + imp["jitter"] + LINK["timeout_margin"]
    slave = build_slave(args, dev, timeout)
    name = _native.service_name(dev.name) if args.name is None else args.name
    _native.check_service_name(name)      # a name, never a pattern: `**` would take every master's
    if args.principal is not None:
        _native.check_principal(args.principal)
    stop = threading.Event()
    with on_terminating_signals(lambda *_: stop.set(), pipe=False):
        drop = args.drop_after
        if drop is not None and not (math.isfinite(drop) and drop >= 0):
            raise ValueError(f"--drop-after {drop}: must be a number of s ≥ 0")
        print(f"rcube slave: mujoco world {args.scene or '(default)'} on {args.listen}, for rcube/{name}/teleop, "
              f"{args.stabiliser}, delay {args.delay_ms:g} ms, jitter {args.jitter_ms:g} ms, loss {args.loss:g}",
              file=sys.stderr, flush=True)
        final = run_slave(slave, name=name, listen=args.listen, connect=args.connect or [], duration=args.duration,
                          drop_after=drop, stop=stop, principal=args.principal, config=args.zenoh_config, **imp)
        print(json.dumps(final, indent=1) if args.json else
              f"rcube slave: {final['counts']['steps']} steps, {final['sent']} samples sent, "
              f"{final['counts']['taken']} master samples taken", flush=True)
        return 0


def register(sub) -> None:
    sp = sub.add_parser("slave", help="run a teleoperation slave (a MuJoCo world) for a master on Zenoh",
                        description="Run a teleoperation slave: a MuJoCo world whose probe tracks the master's handle "
                                    "(rcube serve --teleop) through a spring-damper coupling, sending back the coupling's "
                                    "force for the hand, the probe's contact force and its state (docs/TELEOP.md).")
    sp.add_argument("engine", choices=["mujoco"], help="the physics engine (mujoco)")
    add_device_option(sp)
    sp.add_argument("--scene", metavar="FILE.xml", help="an MJCF world with a probe (default: the table and its objects)")
    sp.add_argument("--name", help="the master's service name (default: the device file's)")
    sp.add_argument("--listen", default="tcp/127.0.0.1:7448", metavar="ENDPOINT",
                    help="where to listen for the master (default tcp/127.0.0.1:7448)")
    sp.add_argument("--connect", action="append", metavar="ENDPOINT", help="also connect to this endpoint (the master's)")
    sp.add_argument("--allow-remote", action="store_true", help="allow --listen and --connect endpoints that are not loopback")
    sp.add_argument("--zenoh-config", metavar="FILE.json5",
                    help="a Zenoh configuration to start from (the user and password, or certificate, --principal needs)")
    sp.add_argument("--principal", metavar="ID",
                    help="answer as this authenticated principal, on rcube/NAME/from/ID/teleop/slave "
                         "(a master run with --senders authenticated)")
    sp.add_argument("--duration", type=float, default=3600.0, metavar="S", help="stop this long after the first master sample")
    sp.add_argument("--drop-after", type=float, metavar="S", help="fall silent this long after the first master sample")
    add_link_options(sp)
    sp.add_argument("--json", action="store_true", help="print the final state as JSON")
    sp.set_defaults(func=run)
