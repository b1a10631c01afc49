"""`rcube device-file`: print a device file."""

from ..device import Device
from . import add_device_option, load_device


def run(args) -> int:
    print(Device.prototype_toml() if args.device is None else load_device(args).to_toml(), end="")
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser("device-file", help="print a device file (the prototype's by default)"))
    sp.set_defaults(func=run)
