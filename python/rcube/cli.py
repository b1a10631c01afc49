"""The `rcube` command."""

from __future__ import annotations

import argparse
import json
import sys

from .device import Device


def _device(args) -> Device:
    return Device.load(args.device)


def cmd_info(args) -> int:
    from .summary import format_summary, summarize

    dev = _device(args)
    s = summarize(dev)
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        print(format_summary(s))
    return 0


def cmd_device_file(args) -> int:
    print(Device.prototype_toml() if args.device is None else _device(args).to_toml(), end="")
    return 0


def cmd_bench(args) -> int:
    from .bench import format_results, run

    r = run(_device(args), n=args.states)
    print(json.dumps(r, indent=2) if args.json else format_results(r))
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rcube", description="The R-CUBE haptic device: model, analyses, runtime.")
    sub = p.add_subparsers(dest="command", required=True)

    def with_device(sp):
        sp.add_argument("--device", metavar="FILE", help="device file (TOML); default: the prototype")
        return sp

    sp = with_device(sub.add_parser("info", help="print the device summary"))
    sp.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    sp.set_defaults(func=cmd_info)

    sp = with_device(sub.add_parser("device-file", help="print a device file (the prototype's by default)"))
    sp.set_defaults(func=cmd_device_file)
    sp = with_device(sub.add_parser("bench", help="throughput of the batched model (make bench)"))
    sp.add_argument("--states", type=int, default=200_000, metavar="N", help="states per call (default 200000)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    sp.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as e:
        print(f"rcube: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
