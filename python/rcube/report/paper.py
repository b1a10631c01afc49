"""The numbers the paper reports (docs/MODEL.md §7), to compare with, never to tune to; and the
page's summary that sets the model's headline numbers beside them (results.json "paper")."""

from __future__ import annotations

from .html import f, table
from .section import Key, Section

THETA_TOTAL_DEG = 134.76            # eq. (2), l_i1 = 65 mm, W_i = 120 mm
STATIC_MAX_NM = 0.22                # "about 0.22 Nm near the middle of the workspace"
FIG9_MAX_NM = 1.0                   # "just above 1 Nm"
SIMSCAPE_BOUND_NM = 8.6e-6          # analytic vs Simscape, "for a total range of about 2 Nm"
FAST_TO_GRAVITY = 5.0               # "almost five times greater"
WORST_CASE = [                      # (total range cm, frequency Hz, N·m), 27 points along U1(R)
    (4.0, 7.0, 3.43),
    (2.0, 7.0, 1.78),
    (4.0, 14.0, 13.32),
    (4.0, 21.0, 29.79),
]

QUOTES = {
    "static": "The maximum torque requirement was found to be about 0.22 Nm near the middle of the workspace.",
    "fig9": "The maximum torque requirement is just above 1 Nm for 7 Hz motion.",
    "worst_points": "Three positions along each axis of the rotated frame, which are the boundaries at two ends "
                    "and the midpoint of the workspace, are used [to] specify 27 measurement points",
    "worst_axis": "The motion is defined along the U1 axis of the rotated frame",
    "worst_where": "The largest torque requirements are calculated when the mechanism is retracted to the lower "
                   "end of the boundary which is the closest location of the end-effector to the world frame origin.",
    "fast": "In fast motion, actuator torques are calculated to be almost five times greater than the torques "
            "required for gravity compensation.",
    "zero": "the torques applied at various locations of the workspace for quasi-static equilibrium are not "
            "constant and even at certain configurations can be zero.",
    "balancing": "A future work is planned for passive gravity balancing to expand this limitation.",
    "limits": "having variable torque requirements limits the range of forces to be applied at the wrist point "
              "in different locations of the workspace.",
}


def _ratio(a, b) -> str:
    return "–" if a is None or not b else f"{a / b:.3f}"


def summary_html(R, fig) -> str:
    wc = [e for e in R["worst_case"] if e["definition"] == "centred_shifted"]
    rows = [
        ["θ_iT from eq. (2)", f(R["theta_total_deg"], 2) + "°", f"{THETA_TOTAL_DEG}°",
         _ratio(R["theta_total_deg"], THETA_TOTAL_DEG)],
        ["static max |τ|, 0.8 N along +z(W) (<code>static_max_torque_nm</code>)", f(R["static_max_torque_nm"]) + " N·m",
         f"about {STATIC_MAX_NM} N·m", _ratio(R["static_max_torque_nm"], STATIC_MAX_NM)],
        ["gravity max |τ_g| (<code>gravity_max_torque_nm</code>)", f(R["gravity_max_torque_nm"]) + " N·m", "–", "–"],
        ["Figure 9 max |τ| (<code>fig9_max_torque_nm</code>)", f(R["fig9_max_torque_nm"], 6) + " N·m",
         f"'just above {FIG9_MAX_NM:g} N·m'", _ratio(R["fig9_max_torque_nm"], FIG9_MAX_NM)],
    ]
    for e in wc:
        rows.append([f"worst case {e['range_cm']:g} cm, {e['freq_hz']:g} Hz ('centred, shifted inside')",
                     f(e["max_torque_nm"]) + " N·m", f"{e['paper_nm']} N·m", _ratio(e["max_torque_nm"], e["paper_nm"])])
    rows.append(["fast-motion / gravity torque", f(R["fast_to_gravity_ratio"], 2) + "×", "'almost five times'",
                 _ratio(R["fast_to_gravity_ratio"], FAST_TO_GRAVITY)])
    return table(["quantity", "this model", "paper", "ratio"], rows)


def _results(r) -> dict:
    return {"paper": {
        "theta_total_deg": THETA_TOTAL_DEG,
        "static_max_torque_nm": STATIC_MAX_NM,
        "fig9_max_torque_nm": FIG9_MAX_NM,
        "fast_to_gravity_ratio": FAST_TO_GRAVITY,
        "worst_case": [{"range_cm": a, "freq_hz": hz, "max_torque_nm": v} for a, hz, v in WORST_CASE],
    }}


SECTION = Section(
    name="summary",
    title="Summary: the paper's numbers beside the model's",
    numbered=False,
    results=_results,
    keys=(Key("paper", "the paper's numbers"),),
    html=summary_html,
)
