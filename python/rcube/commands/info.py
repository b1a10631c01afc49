"""`rcube info`: the device summary."""

import json

from . import add_device_option, load_device


def run(args) -> int:
    from ..summary import format_summary, summarize

    s = summarize(load_device(args))
    print(json.dumps(s, indent=2) if args.json else format_summary(s))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser("info", help="print the device summary"))
    sp.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    sp.set_defaults(func=run)
