"""Loop closure of the open tree, in numpy, from docs/MODEL.md §2-§3 alone.

The open tree (docs/MODEL.md §6) has 18 joints, in this order (`JOINTS`):

    platform_u1, platform_u2, platform_u3        slides along U1, U2, U3 (R frame)
    crank{i}, coupler{i}, link4_{i}, link5_{i}, crank3_{i}   for legs i = 1, 2, 3

Joint values are measured from the home pose θ = 0 (the workspace centre), where the MJCF of
`rcube.mujoco.mjcf` places its bodies:

    platform_uk = W_rk − S_k        crank{i} = θ_i        coupler{i} = −θ_i (it translates)
    link4_{i} = α_i1 − α_i1(0)      link5_{i} = α_i2 − α_i2(0)      crank3_{i} = θ_i

Nothing here calls rcube's native model: the closure is computed again from the device
parameters (closed-form α_i1, α_i2; α̇, α̈ from differentiating d = l4 e4 + l5 e5, a 2×2 solve per
leg), so that MuJoCo's dynamics plus this kinematics are a check of the Rust model that shares
nothing with it but the device description.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEG_JOINTS = ("crank", "coupler", "link4_", "link5_", "crank3_")
JOINTS = ("platform_u1", "platform_u2", "platform_u3") + tuple(
    f"{j}{i}" for i in (1, 2, 3) for j in LEG_JOINTS
)
NQ = len(JOINTS)


def triad(i: int) -> tuple[int, int, int]:
    """(i, a, n) axis indices of leg i (0-based): (U_i, U_a, U_n) = (U_i, U_(i+1), U_(i+2))."""
    return i, (i + 1) % 3, (i + 2) % 3


def leg_joint_index(i: int, joint: str) -> int:
    """Index in JOINTS of `joint` (one of LEG_JOINTS) of leg i (0-based)."""
    return 3 + 5 * i + LEG_JOINTS.index(joint)


def rotation_wr(params: dict) -> np.ndarray:
    """C(W,R) = R_z(α) · R_y(−γ) · R_x(β) from the base angles (docs/MODEL.md §1)."""
    a, b, g = params["base_alpha"], params["base_beta"], params["base_gamma"]
    rz = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[np.cos(-g), 0.0, np.sin(-g)], [0.0, 1.0, 0.0], [-np.sin(-g), 0.0, np.cos(-g)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), -np.sin(b)], [0.0, np.sin(b), np.cos(b)]])
    return rz @ ry @ rx


def gravity_r(params: dict) -> np.ndarray:
    """g(R) = C(W,R)ᵀ (0, 0, −g)."""
    return rotation_wr(params).T @ np.array([0.0, 0.0, -params["gravity"]])


@dataclass
class ClosureState:
    """Loop-consistent open-tree state for N actuator states (joint order JOINTS)."""

    q: np.ndarray  # (N, 18)
    dq: np.ndarray  # (N, 18) = G θ̇
    ddq: np.ndarray  # (N, 18) = G θ̈ + Ġ θ̇
    G: np.ndarray  # (N, 18, 3) = ∂q/∂θ
    wrist: np.ndarray  # (N, 3) W_r in R
    alpha: np.ndarray  # (N, 3, 2) (α_i1, α_i2), absolute


class LoopClosure:
    """q(θ), G(θ) = ∂q/∂θ, q̇ and q̈ of the open tree for a device (its `params`, SI units)."""

    def __init__(self, params: dict):
        self.params = params
        legs = params["legs"]
        self.s = np.array([leg["s"] for leg in legs])
        self.l1 = np.array([leg["l1"] for leg in legs])
        self.half_side = np.array([leg["workspace"] / 2.0 for leg in legs])
        self.alpha_home = self._angles(np.zeros((1, 3)))[0][0]  # (3, 2)

    # -- workspace ------------------------------------------------------------------------
    @property
    def workspace_bounds(self) -> np.ndarray:
        """(3, 2) [min, max] of W_r along U1, U2, U3: S_i ± W_i/2."""
        return np.stack([self.s - self.half_side, self.s + self.half_side], axis=1)

    def theta_of_wrist(self, p) -> np.ndarray:
        """Inverse kinematics (MODEL.md §2): θ_i = asin((W_ri − S_i)/l_i1)."""
        p = np.asarray(p, dtype=np.float64)
        x = (p - self.s) / self.l1
        if np.any(np.abs(x) > 1.0 + 1e-12):
            raise ValueError("wrist point outside the reach of the cranks")
        return np.arcsin(np.clip(x, -1.0, 1.0))

    def wrist_motion(self, p, v, a):
        """θ, θ̇, θ̈ for wrist positions, velocities, accelerations in R (MODEL.md §2)."""
        th = self.theta_of_wrist(p)
        lc = self.l1 * np.cos(th)
        dth = np.asarray(v) / lc
        ddth = (np.asarray(a) + self.l1 * np.sin(th) * dth**2) / lc
        return th, dth, ddth

    # -- the leg chains -------------------------------------------------------------------
    def _angles(self, theta: np.ndarray):
        """Absolute leg angles (N, 3, 2), the vectors d (N, 3, 2) and W_r (N, 3)."""
        s, c = np.sin(theta), np.cos(theta)
        w = self.s + self.l1 * s
        alpha = np.empty(theta.shape + (2,))
        dvec = np.empty(theta.shape + (2,))
        for i, leg in enumerate(self.params["legs"]):
            _, a, n = triad(i)
            (ca, cn), (pa, pn) = leg["coupler_joint"], leg["platform_joint"]
            da = w[:, a] + pa - ca
            dn = w[:, n] + pn - leg["l1"] * c[:, i] - cn
            l4, l5 = leg["l4"], leg["l5"]
            cos2 = (da * da + dn * dn - l4 * l4 - l5 * l5) / (2.0 * l4 * l5)
            if np.any(np.abs(cos2) >= 1.0):
                raise ValueError(f"leg {i + 1}: |p5 - p3| outside the leg's reach (singular)")
            a2 = np.arccos(cos2)
            a1 = np.arctan2(dn, da) - np.arctan2(l5 * np.sin(a2), l4 + l5 * np.cos(a2))
            a1 = np.where(a1 <= -np.pi, a1 + 2.0 * np.pi, np.where(a1 > np.pi, a1 - 2.0 * np.pi, a1))
            alpha[:, i, 0], alpha[:, i, 1] = a1, a2
            dvec[:, i, 0], dvec[:, i, 1] = da, dn
        return alpha, dvec, w

    def __call__(self, theta, dtheta=None, ddtheta=None) -> ClosureState:
        theta = np.atleast_2d(np.asarray(theta, dtype=np.float64))
        nst = theta.shape[0]
        dtheta = np.zeros_like(theta) if dtheta is None else np.broadcast_to(np.asarray(dtheta, dtype=np.float64), theta.shape)
        ddtheta = np.zeros_like(theta) if ddtheta is None else np.broadcast_to(np.asarray(ddtheta, dtype=np.float64), theta.shape)
        s, c = np.sin(theta), np.cos(theta)
        l1 = self.l1
        w_d = l1 * c  # ∂W_rk/∂θ_k
        ddw = l1 * (c * ddtheta - s * dtheta**2)
        alpha, _, w = self._angles(theta)

        q = np.zeros((nst, NQ))
        G = np.zeros((nst, NQ, 3))
        bias = np.zeros((nst, NQ))  # Ġ θ̇
        for k in range(3):
            q[:, k] = w[:, k] - self.s[k]
            G[:, k, k] = w_d[:, k]
            bias[:, k] = -l1[k] * s[:, k] * dtheta[:, k] ** 2
        for i, leg in enumerate(self.params["legs"]):
            _, a, n = triad(i)
            j_crank, j_coupler, j4, j5, j_crank3 = (leg_joint_index(i, j) for j in LEG_JOINTS)
            q[:, j_crank] = theta[:, i]
            q[:, j_coupler] = -theta[:, i]
            q[:, j_crank3] = theta[:, i]
            G[:, j_crank, i] = 1.0
            G[:, j_coupler, i] = -1.0
            G[:, j_crank3, i] = 1.0

            l4, l5 = leg["l4"], leg["l5"]
            a1, a2 = alpha[:, i, 0], alpha[:, i, 1]
            b = a1 + a2
            s1, c1, sb, cb = np.sin(a1), np.cos(a1), np.sin(b), np.cos(b)
            # D = ∂d/∂θ (2×3): d_a = W_ra + const, d_n = W_rn − l_i1 cos θ_i + const
            D = np.zeros((nst, 2, 3))
            D[:, 0, a] = w_d[:, a]
            D[:, 1, n] = w_d[:, n]
            D[:, 1, i] = leg["l1"] * s[:, i]
            # ḋ = A (α̇1, β̇), A = [l4 e4⊥, l5 e5⊥], det A = l4 l5 sin α2 > 0
            det = l4 * l5 * np.sin(a2)
            Ainv = np.empty((nst, 2, 2))
            Ainv[:, 0, 0] = l5 * cb / det
            Ainv[:, 0, 1] = l5 * sb / det
            Ainv[:, 1, 0] = -l4 * c1 / det
            Ainv[:, 1, 1] = -l4 * s1 / det
            Gab = Ainv @ D  # rows: ∂α1/∂θ, ∂β/∂θ
            rates = np.einsum("nij,nj->ni", Gab, dtheta)  # α̇1, β̇
            # d̈ = D θ̈ + Ḋ θ̇ = A (α̈1, β̈) − l4 α̇1² e4 − l5 β̇² e5
            dd_bias = np.zeros((nst, 2))
            dd_bias[:, 0] = ddw[:, a] - w_d[:, a] * ddtheta[:, a]
            dd_bias[:, 1] = (ddw[:, n] - w_d[:, n] * ddtheta[:, n]) + leg["l1"] * c[:, i] * dtheta[:, i] ** 2
            rhs = dd_bias.copy()
            rhs[:, 0] += l4 * rates[:, 0] ** 2 * c1 + l5 * rates[:, 1] ** 2 * cb
            rhs[:, 1] += l4 * rates[:, 0] ** 2 * s1 + l5 * rates[:, 1] ** 2 * sb
            acc_bias = np.einsum("nij,nj->ni", Ainv, rhs)  # (α̈1, β̈) at θ̈ = 0

            q[:, j4] = a1 - self.alpha_home[i, 0]
            q[:, j5] = a2 - self.alpha_home[i, 1]
            G[:, j4] = Gab[:, 0]
            G[:, j5] = Gab[:, 1] - Gab[:, 0]
            bias[:, j4] = acc_bias[:, 0]
            bias[:, j5] = acc_bias[:, 1] - acc_bias[:, 0]

        dq = np.einsum("nqj,nj->nq", G, dtheta)
        ddq = np.einsum("nqj,nj->nq", G, ddtheta) + bias
        return ClosureState(q=q, dq=dq, ddq=ddq, G=G, wrist=w, alpha=alpha)
