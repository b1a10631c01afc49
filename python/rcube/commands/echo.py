"""`rcube echo KEY`: print a service key's messages as `ros2 topic echo` does (one YAML document
per message, `---` between them)."""

from __future__ import annotations

import json
import sys
import threading
import time

from ..extras import require


def _yaml(v, indent: int = 0) -> str:
    pad = "  " * indent
    if isinstance(v, dict):
        out = []
        for k, x in v.items():
            if isinstance(x, dict):
                out.append(f"{pad}{k}:\n{_yaml(x, indent + 1)}")
            elif isinstance(x, list) and x and isinstance(x[0], dict):
                out.append(f"{pad}{k}:\n" + "\n".join(f"{pad}- " + _yaml(e, indent + 1).lstrip() for e in x))
            elif isinstance(x, list):
                out.append(f"{pad}{k}:" + ("" if x else " []") + "".join(f"\n{pad}- {json.dumps(e)}" for e in x))
            else:
                out.append(f"{pad}{k}: {json.dumps(x) if isinstance(x, str) else x}")
        return "\n".join(out)
    return f"{pad}{v}"


def run(args) -> int:
    from ..client import STATE_KEYS, connect, decode, zenoh_config

    suffix = args.key.rsplit("/", 1)[-1]
    if suffix not in STATE_KEYS + ["status", "telemetry"]:
        raise ValueError(f"{args.key}: not a state key; use one of {', '.join(STATE_KEYS + ['status', 'telemetry'])}")
    name = args.name
    if name is None and args.key.startswith("rcube/"):
        name = args.key.split("/")[1]
    if name is None:
        with connect(None, args.connect, timeout=args.timeout, config=args.zenoh_config) as c:
            name = c.name
    zenoh = require("zenoh", "rcube echo")
    done = threading.Event()
    count = [0]
    lock = threading.Lock()

    def on(sample):
        with lock:
            if done.is_set():
                return
            msg = decode(suffix, sample.payload.to_bytes())
            print(_yaml(msg) + "\n---", flush=True)
            count[0] += 1
            if args.count and count[0] >= args.count:
                done.set()

    with zenoh.open(zenoh_config(args.connect, base=args.zenoh_config)) as s:
        s.declare_subscriber(f"rcube/{name}/{suffix}", on)
        deadline = time.monotonic() + args.timeout
        while not done.wait(0.05):
            if count[0] == 0 and time.monotonic() > deadline:
                print(f"rcube echo: nothing on rcube/{name}/{suffix} within {args.timeout} s", file=sys.stderr)
                return 1
    return 0


def register(sub) -> None:
    from ..client import DEFAULT_ENDPOINT

    sp = sub.add_parser("echo", help="print a service key's messages (as ros2 topic echo does)",
                        description="Subscribe to a state key of a running `rcube serve` (measured_cp, measured_cf, "
                                    "operating_state, buttons, ...) and print each message, decoded, as YAML.")
    sp.add_argument("key", metavar="KEY", help="a key suffix (measured_cp) or a whole key (rcube/NAME/measured_cp)")
    sp.add_argument("--name", help="the service (default: the one alive at the endpoint)")
    sp.add_argument("--connect", default=DEFAULT_ENDPOINT, metavar="ENDPOINT", help=f"default {DEFAULT_ENDPOINT}")
    sp.add_argument("--count", type=int, default=0, metavar="N", help="stop after N messages (default: until Ctrl-C)")
    sp.add_argument("--timeout", type=float, default=3.0, metavar="S", help="give up if nothing comes in this long")
    sp.add_argument("--zenoh-config", metavar="FILE.json5",
                    help="a Zenoh configuration to start from (the user and password, or certificate, a service asks for)")
    sp.set_defaults(func=run)
