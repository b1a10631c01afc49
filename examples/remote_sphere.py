"""Render a virtual sphere from outside the servo loop, at 1 kHz, over the network.

Run a service with a hand that pushes down into where the sphere is, then this script:

    rcube serve --hand push:depth=0.015,hold=3 &
    python examples/remote_sphere.py --seconds 5

Each millisecond it takes the latest handle position (measured_cp), computes the sphere's
penalty force F = k (r − |x − c|) n while the handle is inside, and sends it as servo_cf. The
servo adds it to its own scene's force (free here) under the same safety, and its watchdog
ramps it out if this script stops. docs/SERVICE.md compares the stiffness this can render with
a sphere rendered inside the servo: a spring closed through the network is sampled at 1 kHz and
delayed by the transport, so its passivity bound is about ten times lower.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import rcube


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--name", default=None, help="the service (default: the only one at the endpoint)")
    p.add_argument("--connect", default="tcp/127.0.0.1:7447")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--stiffness", type=float, default=150.0, help="N/m (under the bound docs/SERVICE.md gives)")
    p.add_argument("--radius", type=float, default=0.02, help="m")
    p.add_argument("--depth", type=float, default=0.025, help="the sphere's centre below the workspace centre (m)")
    a = p.parse_args()
    with rcube.connect(a.name, a.connect) as dev:
        centre = np.array(dev.info()["workspace"]["centre_w_m"]) - [0.0, 0.0, a.depth]
        deepest, peak = 0.0, 0.0
        t_end = time.monotonic() + a.seconds
        nxt = time.monotonic()
        while time.monotonic() < t_end:
            x = dev.state()["position_w"]
            d = x - centre
            dist = float(np.linalg.norm(d))
            pen = a.radius - dist
            f = a.stiffness * pen * d / dist if pen > 0 and dist > 1e-9 else np.zeros(3)
            dev.set_force(f)
            deepest, peak = max(deepest, pen), max(peak, float(np.linalg.norm(f)))
            nxt += 1e-3
            time.sleep(max(0.0, nxt - time.monotonic()))
        print(f"deepest penetration {deepest * 1e3:.3f} mm, peak force {peak:.4f} N, "
              f"commands refused {dev.stats()['commands_rejected']}")


if __name__ == "__main__":
    main()
