"""`rcube report`: the analysis report (the paper reproduced, and the design analyses it lacks)."""

import time
from pathlib import Path

from ..extras import require
from . import add_device_option, load_device


def run(args) -> int:
    require("matplotlib", "rcube report")  # before the analyses, not after them
    t0 = time.perf_counter()
    dev = load_device(args)  # a bad device file fails here, before anything is written
    from ..report.writer import write_report

    R = write_report(dev, args.out, device_file=args.device, t_start=t0, session=args.session)
    wc = {(e["range_cm"], e["freq_hz"]): e for e in R["worst_case"] if e["definition"] == "centred_shifted"}
    print(f"device                {R['device']['name']}")
    print(f"theta_T (eq. 2)       {R['theta_total_deg']:.2f} deg (paper {R['paper']['theta_total_deg']})")
    print(f"static max |tau|      {R['static_max_torque_nm']:.4f} N·m, 0.8 N along +z(W) (paper about 0.22)")
    print(f"gravity max |tau|     {R['gravity_max_torque_nm']:.4f} N·m")
    print(f"Figure 9 max |tau|    {R['fig9_max_torque_nm']:.6f} N·m (paper just above 1)")
    for (a, f), e in wc.items():
        if e["max_torque_nm"] is not None:
            print(f"worst case {a:g} cm {f:g} Hz  {e['max_torque_nm']:.3f} N·m (paper {e['paper_nm']}, ratio {e['ratio']:.3f})")
    if R.get("teleop"):
        T = R["teleop"]
        print(f"teleoperation         {args.session}: {T['metadata'].get('stabiliser')}, max force on the hand "
              f"{T['max_force_on_hand_n']:.3f} N, stable {T['stable']}")
    if R.get("session"):
        S = R["session"]["summary"] or {}
        print(f"session               {args.session}: scene {S.get('scene')}, {S.get('ticks')} ticks, "
              f"max force {S.get('max_force_n', 0):.3f} N, {len(R['session']['faults'])} faults")
    print(f"timing                computations {R['compute_s']:.2f} s, whole report {R['total_s']:.2f} s")
    print(f"report                {Path(args.out) / 'report.html'}")
    return 0


def register(sub) -> None:
    sp = add_device_option(sub.add_parser("report", help="write the analysis report (HTML, figures, results.json)"))
    sp.add_argument("--out", metavar="DIR", default="out/report", help="output directory (default out/report)")
    sp.add_argument(
        "--session", metavar="FILE.mcap",
        help="add a recorded haptic session's plots and summary (rcube run --record, or rcube teleop --record)"
    )
    sp.set_defaults(func=run)
