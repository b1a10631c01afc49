"""A teleoperation's recording (`rcube teleop --record`) in the report, with `--session`: the
force on the hand and the probe's contact force, the master's handle and the probe, and both
ports' energies over time, with the stability criterion's figures (docs/TELEOP.md). Present
only with such a recording."""

from __future__ import annotations

import json

import numpy as np

from .html import esc, table
from .section import Figure, Key, Section

TELEOP_FIGURE = "teleop"
TELEOP_CAPTION = ("Teleoperation: the force on the hand (master) and the probe's contact force (slave); the master's "
                  "handle and the probe (slave state, 100 Hz) along z; each port's observed energy and what its "
                  "passivity controller dissipated.")


def from_recording(dev, given) -> dict:
    from ..teleop import metrics
    from ..teleop.record import stamp_of, vec

    path, rec = given
    s = rec["samples"]
    ms = [m for _, m in s["teleop/master"]]
    ss = [m for _, m in s["teleop/slave"]]
    st = [m for _, m in s["teleop/slave_state"]]
    if not ms or not ss:
        raise ValueError(f"{path}: no teleoperation samples (teleop/master, teleop/slave) to show")
    t0 = stamp_of(ms[0])
    tm = np.array([stamp_of(m) for m in ms]) - t0
    ts = np.array([stamp_of(m) for m in ss]) - t0
    fm = np.array([vec(m["force"]) for m in ms])
    data = {
        "tm": tm, "ts": ts, "force": fm, "xm": np.array([vec(m["position"]) for m in ms]),
        "contact": np.array([vec(m["contact"]) for m in ss]),
        "obs_m": np.array([m["observed"] for m in ms]), "obs_s": np.array([m["observed"] for m in ss]),
        "dis_m": np.array([m["dissipated"] for m in ms]), "dis_s": np.array([m["dissipated"] for m in ss]),
        "tstate": np.array([x["wall_time"] for x in st]) - t0 if st else np.empty(0),
        "probe": np.array([x["probe"] for x in st]) if st else np.empty((0, 3)),
        "target": np.array([x["target"] for x in st]) if st else np.empty((0, 3)),
    }
    crit = metrics.stability(tm + t0, fm, data["obs_m"], data["obs_s"])
    meta = {k: (json.loads(v) if k in ("impairment", "duration_s", "scale", "drop_slave_after_s") else v)
            for k, v in rec["metadata"].items()}
    results = {
        "file": str(path), "metadata": meta, "master_samples": len(ms), "slave_samples": len(ss),
        "max_force_on_hand_n": float(np.linalg.norm(fm, axis=1).max()),
        "max_contact_force_n": float(np.linalg.norm(data["contact"], axis=1).max()),
        "energy_observed_j": {"master": float(data["obs_m"][-1]), "slave": float(data["obs_s"][-1])},
        "energy_dissipated_j": {"master": float(data["dis_m"][-1]), "slave": float(data["dis_s"][-1])},
        **crit,
    }
    return {"results": results, "data": data}


def plot(S):
    from .session import _pyplot

    d = S["teleop"]["data"]
    fig, axs = _pyplot().subplots(3, 1, figsize=(10, 8.5), sharex=True, layout="constrained")
    for j, a in enumerate("xyz"):
        axs[0].plot(d["tm"], d["force"][:, j], lw=1, color=f"C{j}", label=f"on the hand {a}(W)")
        axs[0].plot(d["ts"], d["contact"][:, j], lw=0.8, ls="--", color=f"C{j}", label=f"probe contact {a}")
    axs[0].set_ylabel("force (N)")
    xm = d["xm"][:, 2]
    axs[1].plot(d["tm"], (xm - xm[0]) * 1e3, lw=1, label="master handle z − start")
    if len(d["tstate"]):
        axs[1].plot(d["tstate"], d["probe"][:, 2] * 1e3, lw=1, label="probe z (slave)")
        axs[1].plot(d["tstate"], d["target"][:, 2] * 1e3, lw=0.8, ls=":", label="mapped master z (slave)")
    axs[1].set_ylabel("mm")
    axs[2].plot(d["tm"], d["obs_m"] * 1e3, lw=1, label="observed, master port")
    axs[2].plot(d["ts"], d["obs_s"] * 1e3, lw=1, label="observed, slave port")
    axs[2].plot(d["tm"], d["dis_m"] * 1e3, lw=0.8, ls="--", label="dissipated, master")
    axs[2].plot(d["ts"], d["dis_s"] * 1e3, lw=0.8, ls="--", label="dissipated (withheld), slave")
    axs[2].set_ylabel("energy (mJ)")
    axs[2].set_xlabel("time from the first master sample (s)")
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right", ncol=3)
    meta = S["teleop"]["results"]["metadata"]
    fig.suptitle(f"rcube teleop: {meta.get('stabiliser')}, hand {meta.get('hand')}, impairment {meta.get('impairment')}",
                 fontsize=9)
    return fig


def fragment(R, fig) -> str:
    T = R.get("teleop")
    if not T:
        return ""
    c = T["criterion"]
    rows = [["stabiliser", esc(str(T["metadata"].get("stabiliser")))],
            ["hand, duration", esc(f"{T['metadata'].get('hand')}, {T['metadata'].get('duration_s')} s")],
            ["impairment", esc(str(T["metadata"].get("impairment")))],
            ["samples master / slave", f"{T['master_samples']} / {T['slave_samples']}"],
            ["max force on the hand", f"{T['max_force_on_hand_n']:.3f} N"],
            ["max contact force on the probe", f"{T['max_contact_force_n']:.3f} N"],
            ["least observed energy master / slave", f"{T['energy_observed_min_j']['master'] * 1e3:.2f} / "
                                                     f"{T['energy_observed_min_j']['slave'] * 1e3:.2f} mJ"],
            ["oscillation above 5 Hz (median of 0.5 s windows)", f"{T['oscillation_rms_n']:.3f} N RMS"],
            ["stable", f"{T['stable']} (energy ≥ −{c['energy_eps_j'] * 1e3:g} mJ, "
                       f"oscillation < {c['oscillation_threshold_n']} N)"]]
    return (f"<p>Recording <code>{esc(T['file'])}</code>: the device's twin as the master of a MuJoCo slave over Zenoh, "
            "both sides' channels as they were sent.</p>" + table(["", "value"], rows, left_cols=(0, 1))
            + fig(TELEOP_FIGURE))


SECTION = Section(
    name="teleop",
    title="Teleoperation session",
    numbered=False,
    input="teleop",
    analyse=from_recording,
    keys=(Key("teleop", "with --session of a teleoperation recording only: its file, metadata, figures and stability"),),
    figures=(Figure(TELEOP_FIGURE, TELEOP_CAPTION, plot),),
    html=fragment,
)
