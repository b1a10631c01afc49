"""`rcube list`: the rcube services alive at an endpoint (their `rcube/<name>/alive` tokens)."""

from __future__ import annotations

import sys


def run(args) -> int:
    from ..client import list_services

    names = list_services(args.connect, timeout=args.timeout, config=args.zenoh_config)
    for n in names:
        print(n)
    if not names:
        print(f"rcube list: no service at {args.connect}", file=sys.stderr)
    return 0 if names else 1


def register(sub) -> None:
    from ..client import DEFAULT_ENDPOINT

    sp = sub.add_parser("list", help="list the rcube services alive at an endpoint",
                        description="Print the name of each rcube service whose liveliness token is seen at the endpoint "
                                    "(multicast scouting is off: services are found where you connect). Exits 1 if none.")
    sp.add_argument("--connect", default=DEFAULT_ENDPOINT, metavar="ENDPOINT", help=f"default {DEFAULT_ENDPOINT}")
    sp.add_argument("--timeout", type=float, default=2.0, metavar="S", help="how long to wait for answers (default 2)")
    sp.add_argument("--zenoh-config", metavar="FILE.json5",
                    help="a Zenoh configuration to start from (the user and password, or certificate, a service asks for)")
    sp.set_defaults(func=run)
