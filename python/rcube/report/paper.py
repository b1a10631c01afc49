"""The numbers the paper reports (docs/MODEL.md §7), to compare with, never to tune to."""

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
