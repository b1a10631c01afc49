"""Beyond the paper, the joint velocity estimators compared on the twin (`rcube.velocity`): lag
on the test motions, the spring push's force ripple, noise in motion and at rest; the default
chosen from them (docs/RUNTIME.md, "Velocity estimation")."""

from __future__ import annotations

import json

import numpy as np

from .. import _native
from .. import velocity as V
from ..device import Device
from .figures import subplots
from .html import table
from .section import Figure, Key, Section


def analyse(dev: Device) -> dict:
    rows = V.compare(dev, duration=10.0, cost=False)
    for r in rows:
        r.pop("spec", None)
    default = V.label(V.parse(dev.params["velocity"]["method"] if dev.params.get("velocity") else "filtered"))
    freqs = np.logspace(0, np.log10(4999), 200)
    responses = {}
    for spec in ("filtered", "tracker"):
        h = np.array([complex(*_native.velocity_response(json.dumps(V.parse(spec)), 10_000.0, f)) for f in freqs])
        responses[V.label(V.parse(spec))] = h / (2j * np.pi * freqs)
    return {"results": {"rows": rows, "default": default, "baseline": rows[0]["velocity"]},
            "data": {"freqs": freqs, "responses": responses}}


def plot(S):
    r, d = S["velocity"]["results"], S["velocity"]["data"]
    fig, axs = subplots(1, 2, figsize=(12, 4.3), constrained_layout=True)
    ax = axs[0]
    for i, row in enumerate(r["rows"]):
        ax.plot(-row["phase_50hz_deg"], row["force_ripple_rms_n"] * 1e3, "o", color=f"C{i}",
                ms=9 if row["velocity"] == r["default"] else 6, label=row["velocity"])
    ax.set_yscale("log")
    ax.set_xlabel("lag at 50 Hz (degrees, 0.2 mm sine)")
    ax.set_ylabel("force_ripple_rms_n on the spring push (mN)")
    ax.set_title("Ripple against lag (lower left is better)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    ax = axs[1]
    for i, (name, h) in enumerate(d["responses"].items()):
        ax.semilogx(d["freqs"], np.degrees(np.angle(h)), color=f"C{i + 3}", label=f"{name}: phase")
    for i, row in enumerate(r["rows"]):
        ax.plot([10, 50], [row["phase_10hz_deg"], row["phase_50hz_deg"]], "o--", color=f"C{i}", lw=0.6, ms=4)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("phase of the estimate (degrees)")
    ax.set_title("Linear estimators' phase (lines); each estimator on the test motions (points)")
    ax.set_ylim(-120, 30)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, which="both")
    return fig


def fragment(R, fig) -> str:
    v = R["velocity"]
    rows = [[r["velocity"] + (" (default)" if r["velocity"] == v["default"] else ""), f"{r['phase_10hz_deg']:.2f}",
             f"{r['gain_10hz']:.3f}", f"{r['phase_50hz_deg']:.2f}", f"{r['gain_50hz']:.3f}",
             f"{r['force_ripple_rms_n']:.4f}", f"{r['motion_noise_mm_s']:.2f}", f"{r['rest_noise_mm_s']:.3f}"]
            for r in v["rows"]]
    base = next(r for r in v["rows"] if r["velocity"] == v["baseline"])
    chosen = next((r for r in v["rows"] if r["velocity"] == v["default"]), None)
    out = ["<p>The loop's velocity comes from the encoders through an estimator; a damping term turns its noise into "
           "force on the hand. Each estimator on the twin: its phase and gain on a 2 mm sine at 10 Hz and a 0.2 mm sine "
           "at 50 Hz through the encoder's quantiser, the spring push's force ripple (the applied force minus its "
           "centred 5 ms mean, RMS while the handle moves faster than 5 mm/s), the same high-frequency part of the "
           "handle speed, and the speed read from a handle at rest on a count's edge.</p>",
           table(["estimator", "phase 10 Hz (°)", "gain", "phase 50 Hz (°)", "gain", "ripple (N)", "motion noise (mm/s)",
                  "rest (mm/s)"], rows)]
    best = min(v["rows"], key=lambda r: r["force_ripple_rms_n"])
    out.append(f"<p>The least ripple, {best['velocity']}'s, is {base['force_ripple_rms_n'] / best['force_ripple_rms_n']:.1f} "
               f"times less than {base['velocity']}'s, and it lags more on the test motions ({best['phase_10hz_deg']:.1f}° "
               f"at 10 Hz, {best['phase_50hz_deg']:.1f}° at 50 Hz against {base['phase_10hz_deg']:.1f}° and "
               f"{base['phase_50hz_deg']:.1f}°): no estimator here has both five times less ripple and no more lag. The "
               f"device's estimator is {v['default']}"
               + (" (its low-pass keeps a virtual damping's factor on passivity at 0.086, where the FOAW's is 1)." if chosen and
                  chosen["velocity"].startswith("filtered") else ".") + "</p>")
    out.append(fig("velocity"))
    return "".join(out)


SECTION = Section(
    name="velocity",
    title="Velocity estimation",
    part="Beyond the paper",
    analyse=analyse,
    keys=(Key("velocity", "the velocity estimators compared: lag, ripple, noise; the default"),),
    figures=(Figure("velocity", "Velocity estimators: force ripple against lag, and phase.", plot),),
    html=fragment,
)
