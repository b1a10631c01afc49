"""The module graph of each Rust crate, and a check that it has no cycle (`make lint`).

  python tools/modgraph.py            fails, naming the modules, if any crate's top-level modules
                                      or the sibling files of any directory module reach each
                                      other in a cycle
  python tools/modgraph.py --graph    prints each crate's edges (what docs/LAYOUT.md draws)
  python tools/modgraph.py --layout   writes them into docs/LAYOUT.md's "Modules" block

A module names another by a path: `use crate::a::…`, `use crate::{a, b::…}`, `crate::a::x` in
code, `super::a` from a module whose parent is the crate root, and, from a file of a directory
module, `super::b` (a sibling). The crate root (lib.rs)
and a directory's mod.rs declare their children and may re-export them: they are not edges.
Comments are left out. Test and bench targets are not modules of the library.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = ROOT / "crates"
COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
USE_GROUP = re.compile(r"\b(crate|super)::\{([^;]*?)\}\s*;", re.S)
PATH = re.compile(r"\b(crate|super)::([a-z_][a-z0-9_]*)")


def _names(text: str, head: str) -> set[str]:
    """The first segments after `crate::` (head "crate") or `super::` (head "super")."""
    out = set()
    for m in USE_GROUP.finditer(text):
        if m.group(1) != head:
            continue
        depth, item = 0, ""
        for ch in m.group(2) + ",":
            if ch == "{":
                depth += 1
            elif ch == "}":
                depth -= 1
            if ch == "," and depth == 0:
                first = item.strip().split("::")[0].strip()
                if re.fullmatch(r"[a-z_][a-z0-9_]*", first) and first != "self":
                    out.add(first)
                item = ""
            else:
                item += ch
    for m in PATH.finditer(USE_GROUP.sub("", text)):
        if m.group(1) == head:
            out.add(m.group(2))
    return out


def _module_files(src: Path) -> dict[str, list[Path]]:
    """Top-level module → its files (a file module, or every file below a directory module)."""
    mods: dict[str, list[Path]] = {}
    for p in sorted(src.iterdir()):
        if p.suffix == ".rs" and p.stem not in ("lib", "main"):
            mods.setdefault(p.stem, []).append(p)
        elif p.is_dir():
            mods.setdefault(p.name, []).extend(sorted(p.rglob("*.rs")))
    return mods


def _text(p: Path) -> str:
    return COMMENT.sub("", p.read_text())


def _crate_names(src: Path, f: Path) -> set[str]:
    """The crate's top-level names a file reaches: `crate::x`, and `super::x` where its parent
    is the crate root (a file module at the top, or a top-level directory's mod.rs)."""
    t = _text(f)
    names = _names(t, "crate")
    if f.parent == src or (f.name == "mod.rs" and f.parent.parent == src):
        names |= _names(t, "super")
    return names


def crate_graph(src: Path) -> dict[str, set[str]]:
    mods = _module_files(src)
    return {m: {n for f in files for n in _crate_names(src, f)} & set(mods) - {m} for m, files in mods.items()}


def sibling_graphs(src: Path) -> dict[str, dict[str, set[str]]]:
    """For each directory module (at any depth), the graph of its sibling files."""
    out = {}
    for d in sorted(p for p in src.rglob("*") if p.is_dir()):
        files = {p.stem: p for p in d.glob("*.rs") if p.stem != "mod"}
        files.update({p.name: p / "mod.rs" for p in d.iterdir() if p.is_dir() and (p / "mod.rs").exists()})
        if len(files) < 2:
            continue
        g = {}
        for name, p in files.items():
            texts = [_text(p)] + ([_text(q) for q in p.parent.rglob("*.rs") if q != p] if p.name == "mod.rs" else [])
            g[name] = {n for t in texts for n in _names(t, "super")} & set(files) - {name}
        out[str(d.relative_to(src))] = g
    return out


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10_000)
    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def crates() -> list[Path]:
    return sorted(p for p in CRATES.iterdir() if (p / "src").is_dir())


def graph_text() -> str:
    out = []
    for c in crates():
        g = crate_graph(c / "src")
        out.append(f"{c.name}:")
        out += [f"  {m} -> {', '.join(sorted(g[m])) or '-'}" for m in sorted(g)]
    return "\n".join(out) + "\n"


def write_layout() -> None:
    """Replace the fenced block under docs/LAYOUT.md's "## Modules" with the graph."""
    path = ROOT / "docs" / "LAYOUT.md"
    text = path.read_text(encoding="utf-8")
    head = text.index("## Modules")
    start = text.index("```text\n", head) + len("```text\n")
    end = text.index("```", start)
    path.write_text(text[:start] + graph_text() + text[end:], encoding="utf-8")


def main(argv: list[str]) -> int:
    if "--layout" in argv:
        write_layout()
    if "--graph" in argv:
        print(graph_text(), end="")
    bad = []
    for c in crates():
        src = c / "src"
        g = crate_graph(src)
        for comp in cycles(g):
            bad.append(f"crates/{c.name}: the modules {', '.join(comp)} reach each other in a cycle")
        for d, sg in sibling_graphs(src).items():
            for comp in cycles(sg):
                bad.append(f"crates/{c.name}/src/{d}: the files {', '.join(comp)} reach each other in a cycle")
    for b in bad:
        print(f"modgraph: {b}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
