"""Shared pieces of the report page: one self-contained HTML file (no network; figures by
relative path), built from results.json alone so that the page and the file cannot disagree.
Here: the skeleton (head, introduction, the results.json table, timing), the CSS and the
table, number and figure helpers; each section writes its own fragment (`SECTION.html`)."""

from __future__ import annotations

import html as _html

CSS = """
body { font-family: system-ui, sans-serif; max-width: 1180px; margin: 1.5em auto; padding: 0 1em; color: #222;
       line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.55em; text-align: right; vertical-align: top; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.85em; color: #555; }
.note { background: #fff8e0; border-left: 4px solid #e0b000; padding: 0.4em 0.8em; }
.ok { color: #070; } .bad { color: #a00; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def esc(x) -> str:
    return _html.escape(str(x))


def f(x, d: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return f"{x:.{d}g}" if abs(x) >= 1e4 or (x != 0 and abs(x) < 1e-3) else f"{x:.{d}f}"
    return esc(x)


def mm(v, d: int = 0) -> str:
    return "(" + ", ".join(f"{x:.{d}f}" for x in v) + ") mm" if v is not None else "–"


def table(headers, rows, left_cols=(0,)) -> str:
    h = "".join(f'<th class="{"l" if i in left_cols else ""}">{c}</th>' for i, c in enumerate(headers))
    body = "".join(
        "<tr>" + "".join(f'<td class="{"l" if i in left_cols else ""}">{c}</td>' for i, c in enumerate(r)) + "</tr>"
        for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def figure(name: str, caption: str, extra: str = "") -> str:
    """A saved figure: its PNG, the caption and a link to its SVG."""
    return (f'<figure><img src="{name}.png" alt="{esc(caption)}">'
            f'<figcaption>{esc(caption)} {extra} (<a href="{name}.svg">SVG</a>)</figcaption></figure>')


def document(R: dict, body: str, keys: list[tuple[str, str]]) -> str:
    """The whole page: the sections' `body`, then the results.json table (`keys`: (names,
    meaning) rows) and the timing."""
    t = R["timing_s"]
    head = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>rcube report: {esc(R['device']['name'])}"
            f"</title><style>{CSS}</style></head><body>")
    intro = (f"<h1>R-CUBE analysis report: {esc(R['device']['name'])}</h1>"
             f"<p>Device file: <code>{esc(R['device']['file'])}</code>. The model of docs/MODEL.md (M.İ.C. Dede et al., "
             f"<i>Analytical Dynamic Analysis of a Kinesthetic Haptic Device</i>), evaluated in closed form. Computations "
             f"{t['compute_s']:.2f} s, figures {t.get('figures_s', 0):.2f} s, the whole report "
             f"{t.get('total_s', 0):.2f} s (device loading to the last figure); "
             f"numbers in <a href=\"results.json\">results.json</a>.</p>")
    timing = "<h3>Timing</h3>" + table(["part", "s"], [[esc(k), f"{v:.3f}"] for k, v in t.items()])
    keys_html = "<h2>results.json</h2>" + table(["key", "meaning"], [[f"<code>{esc(k)}</code>", esc(v)] for k, v in keys],
                                                left_cols=(0, 1))
    return head + intro + body + keys_html + timing + "</body></html>\n"
