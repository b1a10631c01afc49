"""Beyond the paper, transparency: the apparent mass at the handle Λ = J⁻ᵀ M J⁻¹ (what the
user feels of the mechanism's inertia when the controller does not compensate it), over the
workspace and along x(W) through the centre."""

from __future__ import annotations

import numpy as np

from ..device import Device
from .figures import slice_figure, slices, subplots
from .html import mm
from .section import Figure, Key, Section


def apparent_mass(dev: Device, theta: np.ndarray, extra_inertia=None) -> np.ndarray:
    """Λ (..., 3, 3) in R at joint angles θ (kg); `extra_inertia` (3,) adds diag(I) to M (the
    balancing counterweights' rotating inertia)."""
    M = dev.mass_matrix(theta)
    if extra_inertia is not None:
        M = M + np.diag(np.asarray(extra_inertia, dtype=float))
    Jinv = np.linalg.inv(dev.jacobian(theta))
    return np.swapaxes(Jinv, -1, -2) @ M @ Jinv


def line_through_center(dev: Device, direction_W, samples: int = 121) -> tuple[np.ndarray, np.ndarray]:
    """Points c + s e (R) with e = direction_W in R, s over the chord of the cube: (s (n,), p (n, 3))."""
    e = dev.to_device(np.asarray(direction_W, dtype=float))
    e = e / np.linalg.norm(e)
    c = dev.workspace_center
    b = dev.workspace_bounds
    with np.errstate(divide="ignore"):
        smax = np.min(np.where(np.abs(e) > 1e-12, np.minimum(np.abs((b[:, 1] - c) / e), np.abs((b[:, 0] - c) / e)), np.inf))
    s = np.linspace(-smax, smax, samples)
    return s, c + np.outer(s, e)


def analyse(dev: Device, g: dict) -> dict:
    lam = apparent_mass(dev, g["theta"])
    ev = np.linalg.eigvalsh(lam)  # ascending, (N, 3)
    shape = g["shape"]
    k_min, k_max = int(np.argmin(ev[:, 0])), int(np.argmax(ev[:, 2]))
    center = apparent_mass(dev, dev.inverse_kinematics(dev.workspace_center))
    lam_c_w = dev.C_WR @ center @ dev.C_WR.T
    s, pl = line_through_center(dev, (1.0, 0.0, 0.0))
    lam_l = apparent_mass(dev, dev.inverse_kinematics(pl))
    ex = dev.to_device(np.array([1.0, 0.0, 0.0]))
    ez = dev.to_device(np.array([0.0, 0.0, 1.0]))
    along_x = np.einsum("i,nij,j->n", ex, lam_l, ex)
    along_z = np.einsum("i,nij,j->n", ez, lam_l, ez)
    ev_l = np.linalg.eigvalsh(lam_l)
    moving = dev.params["platform_mass"] + sum(leg["m4"] + leg["m5"] for leg in dev.params["legs"])
    results = {
        "lambda_min_kg": float(ev[k_min, 0]),
        "lambda_min_at_mm": (g["points"][k_min] * 1e3).tolist(),
        "lambda_max_kg": float(ev[k_max, 2]),
        "lambda_max_at_mm": (g["points"][k_max] * 1e3).tolist(),
        "lambda_min_range_kg": [float(ev[:, 0].min()), float(ev[:, 0].max())],
        "lambda_max_range_kg": [float(ev[:, 2].min()), float(ev[:, 2].max())],
        "condition_max": float((ev[:, 2] / ev[:, 0]).max()),
        "center_lambda_W_kg": lam_c_w.tolist(),
        "center_eigenvalues_kg": np.linalg.eigvalsh(center).tolist(),
        "along_x_W": {
            "s_mm": [float(s[0] * 1e3), float(s[-1] * 1e3)],
            "mass_along_x_kg": [float(along_x.min()), float(along_x.max())],
            "mass_along_z_kg": [float(along_z.min()), float(along_z.max())],
        },
        "platform_and_legs_mass_kg": moving,
        "center_diagonal_kg": [float(center[i, i]) for i in range(3)],
        "center_shaft_reflected_kg": [leg["shaft_inertia"] / leg["l1"] ** 2 for leg in dev.params["legs"]],
        "normal_mass_kg": [leg["normal_mass"] for leg in dev.params["legs"]],
    }
    data = {
        "eig": ev.reshape(shape + (3,)),
        "line": {"s_mm": s * 1e3, "eig": ev_l, "along_x": along_x, "along_z": along_z},
    }
    return {"results": results, "data": data}


# -- figures -----------------------------------------------------------------------------------
def plot_transparency_maps(S):
    tr = S["transparency"]
    eig = tr["data"]["eig"]
    axes_m = S["grid"]["axes"]
    fig, axs = slice_figure(2, gap_in=0.75)
    slices(fig, axs[0], eig[..., 0], axes_m, cmap="cividis", label="λ_min(Λ) (kg)", xlabels=False)
    slices(fig, axs[1], eig[..., 2], axes_m, cmap="cividis", label="λ_max(Λ) (kg)")
    r = tr["results"]
    fig.suptitle(f"Apparent mass at the handle Λ = J⁻ᵀ M J⁻¹: smallest and largest eigenvalue "
                 f"(over the workspace {r['lambda_min_kg']:.3f}..{r['lambda_max_kg']:.3f} kg)", fontsize=10)
    return fig


def plot_transparency_line(S):
    tr = S["transparency"]
    ln = tr["data"]["line"]
    fig, ax = subplots(figsize=(7, 4), constrained_layout=True)
    for k in range(3):
        ax.plot(ln["s_mm"], ln["eig"][:, k], color="0.5", lw=1, ls=["--", ":", "-."][k], label=f"eigenvalue {k + 1}")
    ax.plot(ln["s_mm"], ln["along_x"], "C0", lw=2, label="along x(W): e_xᵀ Λ e_x")
    ax.plot(ln["s_mm"], ln["along_z"], "C3", lw=2, label="along z(W): e_zᵀ Λ e_z")
    ax.set_xlabel("position along x(W) from the workspace centre (mm)")
    ax.set_ylabel("apparent mass (kg)")
    ax.set_title("Apparent mass along the x(W) chord through the centre")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


# -- the page ----------------------------------------------------------------------------------
def fragment(R, fig) -> str:
    tr = R["transparency"]
    ax = tr["along_x_W"]
    out = [
        f"<p>Λ = J⁻ᵀ M J⁻¹ is the mass the user feels of the mechanism (rotors included) when the controller does not "
        f"compensate inertia. Over the workspace its smallest eigenvalue ranges {tr['lambda_min_range_kg'][0]:.3f}.."
        f"{tr['lambda_min_range_kg'][1]:.3f} kg and its largest {tr['lambda_max_range_kg'][0]:.3f}.."
        f"{tr['lambda_max_range_kg'][1]:.3f} kg (max at {mm(tr['lambda_max_at_mm'])}; condition number up to "
        f"{tr['condition_max']:.2f}). At the centre the eigenvalues are "
        + ", ".join(f"{x:.3f}" for x in tr["center_eigenvalues_kg"]) +
        f" kg. Of the {tr['center_diagonal_kg'][0]:.3f} kg felt along U1 there, {tr['center_shaft_reflected_kg'][0]:.3f} kg "
        f"is the rotor, cranks and coupler reflected through l_11 (I/l_11², growing as 1/cos²θ_1 towards the bounds), "
        f"{tr['normal_mass_kg'][0]:.3f} kg the platform and leg 1's links translating with it (GTM + m_14 + m_15), and "
        f"the rest the other legs' in-plane links. Along the x(W) chord through the "
        f"centre the mass felt along x(W) is {ax['mass_along_x_kg'][0]:.3f}..{ax['mass_along_x_kg'][1]:.3f} kg and along "
        f"z(W) {ax['mass_along_z_kg'][0]:.3f}..{ax['mass_along_z_kg'][1]:.3f} kg.</p>"]
    out.append(fig("transparency_maps") + fig("transparency_line"))
    return "".join(out)


SECTION = Section(
    name="transparency",
    title="Transparency: the apparent mass at the handle",
    part="Beyond the paper",
    analyse=analyse,
    needs=("grid",),
    keys=(Key("transparency", "apparent mass Λ: eigenvalue ranges, centre, along x(W)"),),
    figures=(Figure("transparency_maps", "Apparent mass eigenvalue maps.", plot_transparency_maps),
             Figure("transparency_line", "Apparent mass along x(W).", plot_transparency_line)),
    html=fragment,
)
