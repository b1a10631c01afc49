"""`rcube verify`: the analytic inverse dynamics against MuJoCo (docs/MODEL.md §6)."""

import contextlib
import json
import os
import sys
import time

from ..extras import require
from . import add_device_option, load_device, positive_int


@contextlib.contextmanager
def _stdout_to_stderr():
    """Send anything written to file descriptor 1 (by Python or by a C library) to stderr, so that
    `--json` leaves exactly one JSON object on stdout."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def run(args) -> int:
    require("mujoco", "rcube verify")
    if args.json:
        with _stdout_to_stderr():
            r = _check(args)
        print(json.dumps(r, indent=2))
    else:
        from ..mujoco.verify import format_report

        r = _check(args)
        print(format_report(r))
    return 0 if r["passed"] else 1


def _check(args) -> dict:
    from ..mujoco.verify import verify

    t0 = time.perf_counter()
    dev = load_device(args)
    r = verify(dev, states=args.states, tol=args.tol, rtol=args.rtol, seed=args.seed,
               trajectories=not args.no_trajectories, quiet=False)
    if args.simulate:
        from ..mujoco.simulate import simulation_check

        print("verify: forward simulation ...", file=sys.stderr, flush=True)
        r["simulation"] = sim = simulation_check(dev, duration=args.simulate_duration)
        r["failures"] += [f"simulation: {f}" for f in sim["failures"]]
        r["passed"] = not r["failures"]
        r["seconds"] = time.perf_counter() - t0
    return r


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "verify", help="check the analytic torques against MuJoCo (exit 1 above the tolerance)",
        description="Compare rcube's inverse dynamics with MuJoCo's on random states over the workspace and on "
                    "the paper's trajectories: open tree + projection (docs/MODEL.md §6). Exit code 0 on pass, "
                    "1 on failure, 2 on bad input."))
    sp.add_argument("--states", type=positive_int, default=20000, metavar="N", help="random states (default 20000)")
    sp.add_argument("--tol", type=float, default=1e-12, metavar="X",
                    help="max absolute error on the random states, N·m (default 1e-12)")
    sp.add_argument("--rtol", type=float, default=1e-12, metavar="X",
                    help="max relative error (max|error| / max|tau|) on each trajectory (default 1e-12)")
    sp.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sp.add_argument("--no-trajectories", action="store_true", help="random states only")
    sp.add_argument("--simulate", action="store_true",
                    help="also run the forward-simulation check (closed chain, feed-forward + weak PD)")
    sp.add_argument("--simulate-duration", type=float, default=1.0, metavar="S",
                    help="simulated time per run, s (default 1)")
    sp.add_argument("--json", action="store_true", help="print only one JSON object on stdout (logs on stderr)")
    sp.set_defaults(func=run)
