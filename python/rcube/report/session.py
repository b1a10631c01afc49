"""Plots of a haptic session (a recording or a `Session`'s telemetry): handle position,
force, motor torques and loop timing over time, with the faults marked. Used by
`rcube replay` and, as the report's last section, by `rcube report --session` (present only
with a recording: the section presents an input instead of computing from the device).
matplotlib is imported on first plot, so that `rcube run` (the summary rows) does without it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..extras import require
from .html import esc, table
from .section import Figure, Key, Section

AXES = ("x", "y", "z")
SESSION_FIGURE = "session"
SESSION_CAPTION = ("Haptic session: handle displacement from the workspace centre, force on the hand (applied, "
                   "solid; commanded, dashed), motor torques and loop timing over time; faults in red.")
MAX_POINTS = 20_000


def _pyplot():
    """matplotlib.pyplot on the Agg backend (matplotlib's own style: `rcube replay` keeps it)."""
    matplotlib = require("matplotlib", "plotting a recording")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt

#: The summary figures shown beside the plots: (key, label, unit, digits).
SUMMARY_ROWS = (
    ("scene", "scene", "", None), ("hand", "hand", "", None), ("mode", "mode", "", None),
    ("rt_policy", "scheduling granted", "", None), ("rate_hz_target", "target rate", "Hz", 0),
    ("rate_hz", "achieved rate (ticks / wall time)", "Hz", 1), ("ticks", "ticks", "", None),
    ("deadline_misses", "deadline misses (start > 1 period late)", "", None),
    ("periods_skipped", "release points skipped after stalls", "", None),
    ("release_points_missed", "release points missed (late or skipped)", "", None),
    ("period_jitter_p99_us", "start lateness p99", "µs", 2), ("period_jitter_max_us", "start lateness max", "µs", 1),
    ("tick_compute_p99_us", "tick compute p99 (twin included)", "µs", 2),
    ("tick_compute_max_us", "tick compute max", "µs", 1), ("max_force_n", "max force applied", "N", 3),
    ("max_torque_nm", "max motor torque", "N·m", 4), ("torque_limited_ticks", "ticks torque-limited", "", None),
    ("force_limited_ticks", "ticks force-limited", "", None), ("telemetry_dropped", "telemetry records dropped", "", None),
    ("wall_stiffness_n_per_m", "wall stiffness (first object)", "N/m", 1),
    ("max_penetration_mm", "max penetration", "mm", 3),
    ("energy_to_hand_j", "energy to the hand (∫ F·v dt)", "J", 6),
)


def summary_rows(summary: dict) -> list[tuple[str, str]]:
    rows = []
    for key, label, unit, digits in SUMMARY_ROWS:
        if key not in summary:
            continue
        v = summary[key]
        text = f"{v:.{digits}f}" if digits is not None and isinstance(v, (int, float)) else str(v)
        rows.append((label, f"{text} {unit}".strip()))
    p = summary.get("passivity")
    if isinstance(p, dict) and "passive" in p:
        verdict = "passive" if p["passive"] else "NOT passive"
        rows.append(("passivity (K < 2(b − |B|)/T)",
                     f"{verdict}, margin {p.get('margin_n_per_m', float('nan')):.1f} N/m, "
                     f"b = {p.get('b_n_s_per_m', float('nan')):.4f} N·s/m"))
        for w in p.get("warnings") or []:
            rows.append(("passivity warning", str(w)))
    faults = summary.get("faults") or []
    rows.append(("faults", "; ".join(f["message"] for f in faults) if faults else "none"))
    return rows


def session_results(rec, path) -> dict:
    """The results.json entry of a recording."""
    meta = {k: v for k, v in rec.metadata.items() if k != "config"}
    return {"file": str(path), "metadata": meta, "summary": rec.summary, "faults": rec.faults,
            "ticks": int(len(rec.telemetry.get("tick", [])))}


def _stride(n: int) -> int:
    return max(1, int(np.ceil(n / MAX_POINTS)))


def _bucket_max(x: np.ndarray, k: int) -> np.ndarray:
    """Maxima over consecutive buckets of k samples (spikes stay visible when thinned)."""
    m = len(x) // k * k
    head = x[:m].reshape(-1, k).max(axis=1) if m else np.empty(0)
    return np.concatenate([head, [x[m:].max()]]) if m < len(x) else head


def session_figure(tel: dict, summary: dict | None = None, centre_w=None, title: str | None = None):
    """A four-panel figure: displacement from the workspace centre (W, mm), force applied and
    commanded (W, N), motor torques (N·m), and timing (start lateness and compute, µs)."""
    summary = summary or {}
    t = tel["time"]
    n = len(t)
    if n == 0:
        raise ValueError("the session has no ticks to plot")
    k = _stride(n)
    ts = t[::k]
    pos = tel["pos_w"]
    centre = np.asarray(centre_w) if centre_w is not None else pos[0]
    fig, axs = _pyplot().subplots(4, 1, figsize=(10, 10.5), sharex=True, layout="constrained")
    colors = ("C0", "C1", "C2")
    for j in range(3):
        axs[0].plot(ts, (pos[::k, j] - centre[j]) * 1e3, color=colors[j], lw=1, label=f"{AXES[j]}(W)")
    axs[0].set_ylabel("handle − centre (mm)" if centre_w is not None else "handle − start (mm)")
    for j in range(3):
        axs[1].plot(ts, tel["force_w"][::k, j], color=colors[j], lw=1, label=f"F {AXES[j]}(W) applied")
        axs[1].plot(ts, tel["force_cmd_w"][::k, j], color=colors[j], lw=0.8, ls="--", alpha=0.7,
                    label=f"F {AXES[j]}(W) commanded")
    axs[1].set_ylabel("force on the hand (N)")
    for j in range(3):
        axs[2].plot(ts, tel["torque"][::k, j], color=colors[j], lw=1, label=f"τ{j + 1}")
    axs[2].set_ylabel("motor torque (N·m)")
    late, comp = tel["lateness"] * 1e6, tel["compute"] * 1e6
    if np.any(late > 0) or np.any(comp > 0):
        lm, cm = _bucket_max(late, k), _bucket_max(comp, k)
        tb = t[::k][: len(lm)]
        axs[3].plot(tb, lm, color="C3", lw=0.8, label="start lateness (max per point)")
        axs[3].plot(tb, cm, color="C4", lw=0.8, label="tick compute (max per point)")
        period = 1e6 / summary["rate_hz_target"] if summary.get("rate_hz_target") else None
        if period:
            axs[3].axhline(period, color="k", lw=0.8, ls=":", label="one period")
        axs[3].set_yscale("symlog", linthresh=10)
        axs[3].set_ylim(bottom=0)
        axs[3].legend(fontsize=7, loc="upper right")
    else:
        axs[3].text(0.5, 0.5, "stepped run (simulated clock): no timing", ha="center", va="center",
                    transform=axs[3].transAxes, color="0.4")
    axs[3].set_ylabel("µs")
    axs[3].set_xlabel("session time (s)")
    for f in summary.get("faults") or []:
        for ax in axs:
            ax.axvline(f["time_s"], color="red", lw=0.8, alpha=0.6)
        axs[0].annotate(f["kind"], (f["time_s"], 1), xycoords=("data", "axes fraction"), fontsize=7,
                        color="red", rotation=90, va="top", ha="right")
    for ax in axs[:3]:
        ax.legend(fontsize=7, loc="upper right", ncol=3)
        ax.grid(alpha=0.3)
    axs[3].grid(alpha=0.3)
    if title is None and summary:
        title = (f"rcube session: scene {summary.get('scene')}, hand {summary.get('hand')}, "
                 f"{summary.get('mode')}, {summary.get('rt_policy')}")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_recording(path, out=None, device=None, formats=("png",)) -> list[Path]:
    """Plot an rcube MCAP recording; writes `out` (default: the recording's path with .png)
    and, for each extra format, the same name with that suffix. Returns the files written."""
    from ..device import Device
    from ..session import read_recording

    rec = read_recording(path)
    if not rec.telemetry:
        raise ValueError(f"{path}: no /rcube/ticks messages to plot")
    dev = device or Device.prototype()
    centre = dev.C_WR @ dev.workspace_center
    summary = dict(rec.summary or {})
    if "faults" not in summary:
        summary["faults"] = rec.faults
    fig = session_figure(rec.telemetry, summary, centre_w=centre)
    plt = _pyplot()
    out = Path(out) if out is not None else Path(path).with_suffix(".png")
    if out.is_dir() or not out.name:
        plt.close(fig)
        raise ValueError(f"{out}: a directory: give the image's file name (e.g. session.png)")
    if not out.suffix:
        out = out.with_name(out.name + ".png")      # what matplotlib would write: say so
    if out.suffix.lstrip(".").lower() not in fig.canvas.get_supported_filetypes():
        plt.close(fig)
        raise ValueError(f"{out}: unknown image type {out.suffix!r}: use .png, .svg or .pdf")
    files = []
    for k, ext in enumerate(formats):
        p = out if k == 0 else out.with_suffix(f".{ext}")
        fig.savefig(p, dpi=110)
        if k == 0 and fig.get_layout_engine() is not None:
            fig.set_layout_engine("none")
        files.append(p)
    plt.close(fig)
    return files


# -- the report's section ----------------------------------------------------------------------
def from_recording(dev, given) -> dict:
    """The section's entry from `given` = (path, recording) (`rcube.session.read_recording`)."""
    path, rec = given
    summary = dict(rec.summary or {}, faults=rec.faults)
    return {"results": session_results(rec, path),
            "data": {"telemetry": rec.telemetry, "summary": summary, "centre_w": dev.C_WR @ dev.workspace_center}}


def plot_session(S):
    d = S["session"]["data"]
    return session_figure(d["telemetry"], d["summary"], centre_w=d["centre_w"])


def fragment(R, fig) -> str:
    """The haptic session given with --session: its summary figures and plots (absent otherwise)."""
    S = R.get("session")
    if not S:
        return ""
    rows = [[esc(label), esc(value)] for label, value in summary_rows(S["summary"] or {})]
    meta = S.get("metadata") or {}
    return (f"<p>Recording <code>{esc(S['file'])}</code> (device {esc(meta.get('device', '–'))}, backend "
            f"{esc(meta.get('backend', '–'))}, {esc(meta.get('mode', '–'))}): the servo loop on "
            f"{'the digital twin' if meta.get('backend') == 'twin' else 'a recording played back'}, "
            f"{S['ticks']} ticks. Timing figures are those of the machine that ran it; the force is the one "
            "the device applied to the hand after the safety layer.</p>"
            + table(["", "value"], rows, left_cols=(0, 1))
            + f'<figure><img src="{SESSION_FIGURE}.png" alt="{esc(SESSION_CAPTION)}"><figcaption>{esc(SESSION_CAPTION)} '
            f'(<a href="{SESSION_FIGURE}.svg">SVG</a>)</figcaption></figure>')


SECTION = Section(
    name="session",
    title="Haptic session",
    numbered=False,
    input="session",
    analyse=from_recording,
    keys=(Key("session", "with --session only: the recording's file, metadata, summary, faults and tick count"),),
    figures=(Figure(SESSION_FIGURE, SESSION_CAPTION, plot_session),),
    html=fragment,
)
