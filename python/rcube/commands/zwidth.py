"""`rcube zwidth`: the measured Z-width of a device on its twin, cached per device file."""

from __future__ import annotations

import json

from . import add_device_option, load_device


def format_map(z: dict) -> str:
    lines = [f"Z-width of {z['device']} (largest stable wall stiffness, N/m; analytic bound 2 (b − |B| g)/T beside it)",
             f"  {z['seconds']:.1f} s on {z['workers']} workers" + (f", cached in {z['cache']}" if z.get("cache") else "")]
    rates = z["rates_hz"]
    lines.append("  B (N·s/m) " + "".join(f"{r:>22g} Hz" for r in rates))
    for b in z["dampings_n_s_per_m"]:
        row = f"  {b:>9g} "
        for r in rates:
            c = next(c for c in z["curves"] if c["rate_hz"] == r and c["damping_n_s_per_m"] == b)
            k, a = c["k_max_n_per_m"], c["k_analytic_n_per_m"]
            mark = "*" if c["saturated"] else " "
            row += f"{k:>12.0f}{mark} ({'–' if a is None else f'{a:.0f}':>7})   "
        lines.append(row)
    lines.append("  * the safety layer's force or torque limit acted in a stable trial")
    return "\n".join(lines)


def run(args) -> int:
    from .. import zwidth

    dev = load_device(args)
    z = None if args.force else zwidth.cached(dev, args.velocity)
    if z is None:
        z = zwidth.sweep(dev, args.velocity, workers=args.workers, progress=not args.json)
    else:
        z["cache"] = str(zwidth.cache_path(dev, args.velocity))
    if args.json:
        print(json.dumps({k: v for k, v in z.items()}, indent=1))
    else:
        print(format_map(z))
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser(
        "zwidth", help="measure the device's Z-width on its twin: the wall stiffness it renders stably, per damping and rate",
        description="For each virtual damping B and servo rate (1, 2, 5, 10 kHz), bisect the largest wall stiffness K "
                    "the twin renders stably (friction, encoder and potentiometer quantisation, the velocity "
                    "estimator, the hand's impedance, the safety layer as configured), every core busy. The map is "
                    "cached per device file (keyed by its content and the estimator): rcube info, the service's info "
                    "and the report quote it."))
    sp.add_argument("--velocity", metavar="SPEC", help="the velocity estimator (default the device's)")
    sp.add_argument("--workers", type=int, metavar="N", help="threads (default: every core)")
    sp.add_argument("--force", action="store_true", help="measure again even when cached")
    sp.add_argument("--json", action="store_true", help="print the map, with every trial, as JSON")
    sp.set_defaults(func=run)
