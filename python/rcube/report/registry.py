"""The report's sections in page order, and everything assembled from their declarations
(`rcube.report.section.Section`): the computations, results.json, the figures and the page.
A new section is a module with a `SECTION` and one line in `SECTIONS`."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
import traceback
from pathlib import Path

import numpy as np

from ..device import Device
from . import (
    balancing,
    capability,
    dynamics,
    figures,
    html,
    paper,
    sensitivity,
    session,
    sizing,
    statics,
    stiffness,
    teleop,
    transparency,
    velocity,
    workspace,
    worst_case,
    zwidth,
)
from .common import NullProgress, Progress, grid
from .section import Key, KeyGroup, Section

SECTIONS: tuple[Section, ...] = (
    paper.SECTION,          # the summary: the paper's numbers beside the model's
    workspace.SECTION,
    statics.SECTION,
    dynamics.SECTION,
    worst_case.SECTION,
    sensitivity.SECTION,    # shown within the worst cases
    sizing.SECTION,
    transparency.SECTION,
    capability.SECTION,
    balancing.SECTION,
    stiffness.SECTION,
    velocity.SECTION,
    zwidth.SECTION,
    session.SECTION,        # with --session only
    teleop.SECTION,         # with --session of a teleoperation only
)

#: The report's own keys: first in results.json (not in the page's table) ...
HEAD_KEYS = (
    Key("schema_version", "the layout of this file (1)"),
    Key("device", "the device's name, its file and whether it is the prototype"),
)
#: ... and after the sections' keys (those of sections presenting an input come last).
SECONDS = KeyGroup("seconds: {}", "; ")
TAIL_KEYS = (
    Key("compute_s", "all computations", group=SECONDS),
    Key("total_s", "the whole report up to writing the page", group=SECONDS),
    Key("timing_s", "per part", group=SECONDS),
    Key("figures", "the figure files"),
)
NOT_COMPUTED = {"available": False, "note": "not computed"}


def _check(sections) -> None:
    """Fail at import on a section that could not be assembled: a name used twice, a need not
    computed before it, a figure or a key declared twice."""
    known = {"grid"}
    for s in sections:
        if s.name in known or s.name == "timing":
            raise ValueError(f"report section {s.name!r}: the name is taken")
        missing = [n for n in s.needs if n not in known]
        if missing:
            raise ValueError(f"report section {s.name!r} needs {missing}, not computed before it")
        known.add(s.name)
    for what, names in (("figure", [fg.name for s in sections for fg in s.figures]),
                        ("results.json key", [k.name for k in HEAD_KEYS + TAIL_KEYS]
                         + [k.name for s in sections for k in s.keys])):
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"report {what}s declared twice: {dup}")


_check(SECTIONS)


def _present(s: Section, S: dict) -> bool:
    """Whether section s is in the report whose computed sections are S."""
    return s.name in S or (s.analyse is None and s.input is None)


def _given(s: Section, inputs) -> bool:
    return s.input is None or s.input in inputs


# -- the computations ---------------------------------------------------------------------------
def compute(dev: Device, progress: Progress | None = None, step: float = 0.005,
            sensitivity: bool = True, inputs: dict | None = None, skip=()) -> dict:
    """Every computation of the report for one device. Returns {section: {"results", "data"}},
    "grid" and "timing" (seconds per section and in total, "compute_s").

    `inputs`: the optional inputs sections present, e.g. {"session": (path, recording)};
    `skip`: sections to leave out, their results {"available": False, "note": "not computed"}
    (`sensitivity=False` skips the geometry sensitivity, the longest computation)."""
    progress = progress or NullProgress()
    inputs = {k: v for k, v in (inputs or {}).items() if v is not None}
    skip = set(skip) | (set() if sensitivity else {"sensitivity"})
    out, timing = {}, {}
    t0 = time.perf_counter()

    def run(name, fn):
        t = time.perf_counter()
        out[name] = fn()
        timing[name] = time.perf_counter() - t
        progress.step(name, stage="computing")

    run("grid", lambda: grid(dev, step))
    for s in SECTIONS:
        if s.input is not None:
            if s.input in inputs:
                out[s.name] = s.analyse(dev, inputs[s.input])
        elif s.analyse is None:
            continue
        elif s.name in skip:
            out[s.name] = {"results": dict(NOT_COMPUTED), "data": None}
        else:
            run(s.name, lambda s=s: s.analyse(dev, *(out[n] for n in s.needs)))
    timing["compute_s"] = time.perf_counter() - t0
    out["timing"] = timing
    return out


def steps(inputs=()) -> int:
    """Progress steps of a whole report given these inputs: the grid, each computation, each
    figure and the page."""
    computed = sum(1 for s in SECTIONS if s.analyse is not None and s.input is None)
    drawn = sum(len(s.figures) for s in SECTIONS if _given(s, inputs))
    return 1 + computed + drawn + 1


# -- results.json ---------------------------------------------------------------------------------
def result_keys(inputs=()) -> list[str]:
    """The top-level keys of results.json, in order, for a report given these inputs."""
    own = [s for s in SECTIONS if s.input is None]
    keys = [k.name for k in HEAD_KEYS]
    keys += [k.name for s in own for k in s.keys if k.headline]
    keys += [k.name for s in own for k in s.keys if not k.headline]
    keys += [k.name for k in TAIL_KEYS]
    keys += [k.name for s in SECTIONS if s.input is not None and s.input in inputs for k in s.keys]
    return keys


def _clean(x):
    """JSON-ready: numpy scalars and arrays to Python, NaN and inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if np.isfinite(x) else None
    return x


def results_json(dev: Device, sections: dict, device_file: str | None = None,
                 figures: list[str] | None = None, timing: dict | None = None) -> dict:
    """results.json from the computed `sections` (`compute`): each section's entries in the
    declared order; an entry a section does not declare (or a declared one it leaves out) is an
    error, so that the declared keys and the file cannot drift apart."""
    r = {s.name: sections[s.name]["results"] for s in SECTIONS if s.name in sections}
    timing = dict(sections["timing"], **(timing or {}))
    values = {
        "schema_version": 1,
        "device": {"name": dev.name, "file": device_file or "(built-in prototype)",
                   "is_prototype": dev.to_toml() == Device.prototype().to_toml()},
    }
    for s in SECTIONS:
        if _present(s, sections):
            values.update(s.entries(r))
    values.update({"compute_s": timing.get("compute_s"), "total_s": timing.get("total_s"), "timing_s": timing,
                   "figures": figures or []})
    names = result_keys([s.input for s in SECTIONS if s.input is not None and s.name in sections])
    if set(values) != set(names):
        raise RuntimeError(f"results.json: written but not declared {sorted(set(values) - set(names))}, "
                           f"declared but not written {sorted(set(names) - set(values))}")
    return _clean({k: values[k] for k in names})


# -- figures --------------------------------------------------------------------------------------
def figure_list(inputs=()) -> list:
    """The figures a report given these inputs draws, in order (`section.Figure`)."""
    return [fg for s in SECTIONS if _given(s, inputs) for fg in s.figures]


def draw_all(S: dict, out_dir: Path, progress=None, processes: int | None = None) -> list[str]:
    """Draw and save (PNG and SVG) the figures of every section in S; returns the file names, in
    the figures' order. Drawing is matplotlib's Python, one core a figure: with `processes` > 1
    (default: the cores this process may run on) forked processes draw too, each taking the
    next figure not yet taken, so that the figures are the same files in less time."""
    figures.pyplot()  # the report's style, before the first figure (and before a fork)
    todo = [fg for s in SECTIONS if _present(s, S) for fg in s.figures]
    n = _drawing_processes(processes, len(todo))
    if n <= 1:
        files = []
        for fg in todo:
            files += figures.save(fg.draw(S), out_dir, fg.name)
            if progress is not None:
                progress.step(f"figure {fg.name}", stage="drawing figures")
        return files
    return _draw_forked(S, todo, out_dir, progress, n)


def _drawing_processes(processes: int | None, figures_n: int) -> int:
    """How many processes draw: `processes`, else the usable cores; 1 where fork is missing or
    another thread runs here (a forked child has only the thread that forked)."""
    if processes is None:
        processes = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if processes < 1:
        raise ValueError(f"report: processes {processes!r} must be at least 1")
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return 1
    return max(1, min(processes, figures_n))


def _claims(counter, n: int):
    """The indices of the figures this process takes, one at a time, from the shared counter."""
    while True:
        with counter.get_lock():
            i = counter.value
            counter.value = i + 1
        if i >= n:
            return
        yield i


def _draw_worker(S, todo, out_dir, counter, results) -> None:
    i = None
    try:
        for i in _claims(counter, len(todo)):
            results.put((i, figures.save(todo[i].draw(S), out_dir, todo[i].name), None))
    except BaseException as e:  # sent to the parent, which raises it
        try:
            results.put((i, None, e))
        except Exception:  # an exception that does not pickle: its text
            results.put((i, None, RuntimeError(f"{type(e).__name__}: {e}\n{traceback.format_exc()}")))


def _draw_forked(S, todo, out_dir, progress, n: int) -> list[str]:
    ctx = multiprocessing.get_context("fork")
    counter, results = ctx.Value("i", 0), ctx.SimpleQueue()
    done: dict[int, list[str]] = {}

    def finished(i: int, files: list[str]) -> None:
        done[i] = files
        if progress is not None:
            progress.step(f"figure {todo[i].name}", stage="drawing figures")

    def collect() -> None:
        while not results.empty():
            i, files, error = results.get()
            if error is not None:
                raise RuntimeError(f"report: figure {todo[i].name if i is not None else '?'} failed") from error
            finished(i, files)

    procs = [ctx.Process(target=_draw_worker, args=(S, todo, out_dir, counter, results), daemon=True)
             for _ in range(n - 1)]
    ok = False
    try:
        for p in procs:
            p.start()
        for i in _claims(counter, len(todo)):
            finished(i, figures.save(todo[i].draw(S), out_dir, todo[i].name))
            collect()
        while len(done) < len(todo):
            collect()
            if len(done) < len(todo) and results.empty():
                if not any(p.is_alive() for p in procs) and results.empty():
                    missing = [todo[i].name for i in range(len(todo)) if i not in done]
                    raise RuntimeError(f"report: the drawing processes ended without drawing {missing} "
                                       f"(exit codes {[p.exitcode for p in procs]})")
                time.sleep(0.005)
        ok = True
    finally:
        with counter.get_lock():
            counter.value = len(todo)  # nothing more to take
        for p in procs:
            if not ok and p.is_alive():
                p.terminate()
            p.join()
    return [f for i in range(len(todo)) for f in done[i]]


# -- the page -------------------------------------------------------------------------------------
def key_rows() -> list[tuple[str, str]]:
    """The page's results.json table: (names, meaning), consecutive keys of one group in one row."""
    own = [s for s in SECTIONS if s.input is None]
    keys = ([k for s in own for k in s.keys if k.headline] + [k for s in own for k in s.keys if not k.headline]
            + list(TAIL_KEYS) + [k for s in SECTIONS if s.input is not None for k in s.keys])
    rows, i = [], 0
    while i < len(keys):
        j = i + 1
        while keys[i].group is not None and j < len(keys) and keys[j].group == keys[i].group:
            j += 1
        run = keys[i:j]
        meaning = run[0].meaning if run[0].group is None else run[0].group.row([k.meaning for k in run])
        rows.append((", ".join(k.name for k in run), meaning))
        i = j
    return rows


def page(R: dict) -> str:
    """report.html from results.json R: each section's heading and fragment in page order.
    Headings are numbered in order; consecutive sections of one part are h3 under its h2."""
    captions = {fg.name: fg.caption for s in SECTIONS for fg in s.figures}

    def fig(name: str, extra: str = "") -> str:
        return html.figure(name, captions[name], extra)

    out, n, part = [], 0, None
    for s in SECTIONS:
        body = s.html(R, fig) if s.html is not None else ""
        if not body:
            continue
        if s.part is not None:
            if s.part != part:
                n += 1
                out.append(f"<h2>{n}. {s.part}</h2>")
            out.append(f"<h3>{s.title}</h3>")
        elif s.numbered:
            n += 1
            out.append(f"<h2>{n}. {s.title}</h2>")
        else:
            out.append(f"<h2>{s.title}</h2>")
        part = s.part
        out.append(body)
    return html.document(R, "".join(out), key_rows())
