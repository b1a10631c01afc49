"""`rcube export-mjcf`: the device as a MuJoCo model (MJCF)."""

import sys

import numpy as np

from . import add_device_option, load_device


def run(args) -> int:
    from ..mujoco.mjcf import build_mjcf

    dev = load_device(args)
    xml = build_mjcf(dev, frame=args.frame, closed=not args.open_tree, timestep=args.timestep,
                     hold_torque=dev.gravity_torque(np.zeros(3)))
    if args.output in (None, "-"):
        sys.stdout.write(xml)
    else:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(xml)
        except OSError as e:
            # (A write or close that fails carries no file name: a full disk said only "[Errno 28]".)
            raise OSError(e.errno, f"{args.output}: {e.strerror or e}: the model was not written") from None
        print(f"rcube: wrote {args.output} ({dev.name}: "
              f"{'open tree' if args.open_tree else 'closed loops, motors motor1..motor3 on the cranks'}, "
              f"site 'wrist'; keyframe 'home' holds it against gravity)", file=sys.stderr)
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "export-mjcf", help="write the device as a MuJoCo model (MJCF)",
        description="Write a MuJoCo model of the device: loops closed by equality constraints, motors on the "
                    "three cranks (ctrl = torque, N·m), site 'wrist' at the wrist point, gravity along -z(W); "
                    "keyframe 'home' is the workspace centre with the gravity-compensation torques as ctrl."))
    sp.add_argument("-o", "--output", metavar="FILE", help="output file (default: stdout)")
    sp.add_argument("--frame", choices=("world", "device"), default="world",
                    help="world: upright in W (default); device: built in R with gravity g(R)")
    sp.add_argument("--timestep", type=float, default=1e-3, metavar="S", help="simulation time step (default 0.001 s)")
    sp.add_argument("--open-tree", action="store_true",
                    help="the open tree of docs/MODEL.md §6 instead (no constraints, no motors)")
    sp.set_defaults(func=run)
