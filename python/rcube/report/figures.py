"""Shared pieces of the report's figures: matplotlib on the Agg backend with the report's style
(imported on first use, so that computing the report needs no plotting), saving a figure as
PNG and SVG, and the slice maps over the workspace grid. Each section draws its own figures
(its module's `SECTION.figures`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..extras import require
from .common import slice_indices

STYLE = {
    "figure.dpi": 100, "savefig.dpi": 110, "font.size": 9, "axes.titlesize": 9,
    "axes.grid": False, "svg.fonttype": "none", "image.origin": "lower",
}
_plt = None


def pyplot():
    """matplotlib.pyplot on the Agg backend with the report's style (set once, on first use)."""
    global _plt
    if _plt is None:
        matplotlib = require("matplotlib", "the report's figures")
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plt.rcParams.update(STYLE)
        _plt = plt
    return _plt


def subplots(*args, **kwargs):
    return pyplot().subplots(*args, **kwargs)


def figure(*args, **kwargs):
    return pyplot().figure(*args, **kwargs)


def save(fig, out_dir: Path, name: str) -> list[str]:
    """`name`.png and `name`.svg; the layout is computed once, on the first write."""
    files = []
    for k, ext in enumerate(("png", "svg")):
        p = Path(out_dir) / f"{name}.{ext}"
        fig.savefig(p)
        if k == 0 and fig.get_layout_engine() is not None:
            fig.set_layout_engine("none")
        files.append(p.name)
    pyplot().close(fig)
    return files


# -- slice maps over the grid ------------------------------------------------------------------
def slice_figure(nrows: int, ncols: int = 5, title_in: float = 0.75, gap_in: float = 0.75):
    """A figure of nrows × ncols square panels with room on the right for a colour bar per
    row, laid out by hand (a layout engine costs seconds on this many panels)."""
    W, panel, left, right, bottom = 15.0, 2.35, 0.75, 1.35, 0.55
    H = title_in + nrows * panel + (nrows - 1) * gap_in + bottom
    fig, axs = subplots(nrows, ncols, figsize=(W, H), squeeze=False, gridspec_kw=dict(
        left=left / W, right=1 - right / W, top=1 - title_in / H, bottom=bottom / H,
        wspace=0.14, hspace=gap_in / panel))
    return fig, axs


def slices(fig, axs, values, axes_m, *, cmap="viridis", vmin=None, vmax=None, label="", mark=None,
           contour=None, xlabels=True):
    """Slices of values (n1, n2, n3) on U2–U3 planes at a few U1 values, one per axes in axs,
    with a colour bar right of the row."""
    n1 = values.shape[0]
    idx = slice_indices(n1, len(axs))
    if mark is not None and mark[0] not in idx:  # show the marked point's own slice instead of the nearest
        k = int(np.argmin([abs(i - mark[0]) for i in idx]))
        idx[k] = int(mark[0])
    a2, a3 = axes_m[1] * 1e3, axes_m[2] * 1e3
    ext = [a2[0], a2[-1], a3[0], a3[-1]]
    vmin = np.nanmin(values) if vmin is None else vmin
    vmax = np.nanmax(values) if vmax is None else vmax
    im = None
    for k, (ax, i) in enumerate(zip(axs, idx)):
        im = ax.imshow(values[i].T, extent=ext, cmap=cmap, vmin=vmin, vmax=vmax, aspect="auto",
                       interpolation="nearest")
        if contour is not None and np.nanmin(values[i]) < contour < np.nanmax(values[i]):
            ax.contour(a2, a3, values[i].T, levels=[contour], colors="w", linewidths=0.8)
        ax.set_title(f"U1 = {axes_m[0][i] * 1e3:.0f} mm")
        if xlabels:
            ax.set_xlabel("U2 (mm)")
        if k > 0:
            ax.set_yticklabels([])
        if mark is not None and i == mark[0]:
            ax.plot(a2[mark[1]], a3[mark[2]], "r+", ms=12, mew=2, clip_on=False)
    axs[0].set_ylabel("U3 (mm)")
    pos = axs[-1].get_position()
    cax = fig.add_axes([pos.x1 + 0.008, pos.y0, 0.010, pos.height])
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(label)
    return im


def argmax_idx(a):
    return np.unravel_index(int(np.nanargmax(a)), a.shape)
