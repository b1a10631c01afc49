"""The documentation follows the code: the runtime's name lists are documented, links resolve,
and the README stays short."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from rcube import session

ROOT = Path(__file__).resolve().parent.parent
RUNTIME_MD = ROOT / "docs" / "RUNTIME.md"
MARKDOWN = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def runtime_doc() -> str:
    return RUNTIME_MD.read_text(encoding="utf-8")


@pytest.mark.parametrize("key", [k for k, _ in session.SCHEMA["summary_keys"]])
def test_every_summary_key_is_documented(key):
    assert f"`{key}`" in runtime_doc(), f"summary key {key!r} is not in docs/RUNTIME.md"


def test_the_summary_table_lists_exactly_the_summary_keys():
    text = runtime_doc()
    part = text[text.index("## The summary"):]
    part = part[:part.index("\n## ", 1)]
    rows = re.findall(r"^\| `([a-z0-9_]+)` \|", part, flags=re.M)
    assert sorted(rows) == sorted([k for k, _ in session.SCHEMA["summary_keys"]] + ["playback"])


@pytest.mark.parametrize("key", sorted(session.SAFETY_KEYS))
def test_every_safety_key_is_documented(key):
    assert f"`{key}`" in runtime_doc(), f"safety key {key!r} is not in docs/RUNTIME.md"


@pytest.mark.parametrize("name", sorted(session.FAULT_BITS))
def test_every_fault_is_documented(name):
    assert f"`{name}`" in runtime_doc(), f"fault {name!r} is not in docs/RUNTIME.md"


def relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    targets = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL or an anchor on the same page
        targets.append(target.split("#", 1)[0])
    return targets


@pytest.mark.parametrize("path", MARKDOWN, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_files(path):
    missing = [t for t in relative_links(path) if not (path.parent / t).exists()]
    assert not missing, f"{path.relative_to(ROOT)} links to missing files: {missing}"


def test_the_readme_is_at_most_8_kb():
    size = (ROOT / "README.md").stat().st_size
    assert size <= 8192, f"README.md is {size} bytes"


def _modgraph(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, str(ROOT / "tools" / "modgraph.py"), *args], capture_output=True, text=True)


def test_layout_shows_every_crate():
    text = (ROOT / "docs" / "LAYOUT.md").read_text(encoding="utf-8")
    crates = sorted(p.parent.name for p in (ROOT / "crates").glob("*/Cargo.toml"))
    assert len(crates) >= 7
    missing = [c for c in crates if f"`crates/{c}`" not in text or f"(crates/{c})" not in text]
    assert not missing, f"docs/LAYOUT.md does not show the crates {missing} (in its graph and its table)"


def test_layout_module_graph_is_the_code_s():
    """The graph in docs/LAYOUT.md is what tools/modgraph.py finds: a crate or a top-level module
    missing from it, or an edge that changed, fails here."""
    text = (ROOT / "docs" / "LAYOUT.md").read_text(encoding="utf-8")
    part = text[text.index("## Modules"):]
    block = part[part.index("```text\n") + len("```text\n"):]
    block = block[:block.index("```")]
    found = _modgraph("--graph")
    assert found.returncode == 0, found.stderr
    assert block == found.stdout, "docs/LAYOUT.md's module graph differs from `python tools/modgraph.py --graph`"
    for crate in (ROOT / "crates").glob("*/src"):
        mods = {p.stem for p in crate.glob("*.rs")} - {"lib", "main"} | {p.name for p in crate.iterdir() if p.is_dir()}
        listed = set(re.findall(r"^  ([a-z_0-9]+) ->", block.split(f"{crate.parent.name}:\n", 1)[1].split("\n\n")[0], flags=re.M))
        assert mods <= listed, f"{crate.parent.name}: modules {sorted(mods - listed)} are not in docs/LAYOUT.md"


def test_modgraph_finds_a_cycle(tmp_path):
    """The cycle check itself: two modules that name each other fail it, by name."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("modgraph", ROOT / "tools" / "modgraph.py")
    mg = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mg)
    src = tmp_path / "src"
    (src / "d").mkdir(parents=True)
    (src / "lib.rs").write_text("pub mod a;\npub mod b;\npub mod c;\npub mod d;\n")
    (src / "a.rs").write_text("use crate::b::X;\n// crate::c in a comment is not an edge\n")
    (src / "b.rs").write_text("use crate::{c::Y, a};\n")
    (src / "c.rs").write_text("pub struct Y;\n")
    (src / "d" / "mod.rs").write_text("mod p;\nmod q;\n")
    (src / "d" / "p.rs").write_text("use super::q::Z;\n")
    (src / "d" / "q.rs").write_text("use super::p::W;\n")
    g = mg.crate_graph(src)
    assert g == {"a": {"b"}, "b": {"a", "c"}, "c": set(), "d": set()}
    assert mg.cycles(g) == [["a", "b"]]
    assert mg.cycles(mg.sibling_graphs(src)["d"]) == [["p", "q"]]
    assert _modgraph().returncode == 0, "the workspace itself has a module cycle: " + _modgraph().stderr


def test_a_crate_built_without_its_unit_test_harness_has_no_unit_test():
    # `[lib] test = false` saves the suite a harness build and link where there is nothing to
    # run; a unit test added there would never run, so it fails here instead.
    import tomllib

    for manifest in sorted((ROOT / "crates").glob("*/Cargo.toml")):
        lib = tomllib.loads(manifest.read_text()).get("lib", {})
        if lib.get("test", True):
            continue
        for f in sorted((manifest.parent / "src").rglob("*.rs")):
            text = f.read_text()
            assert "#[test]" not in text and "#[cfg(test)]" not in text, \
                f"{f.relative_to(ROOT)}: a unit test in a crate with `test = false` never runs: move it to the crate's tests/"
        if lib.get("doctest", True):
            continue
        for f in sorted((manifest.parent / "src").rglob("*.rs")):
            assert not re.search(r"^\s*//[/!] ```(rust)?\s*$", f.read_text(), re.M), \
                f"{f.relative_to(ROOT)}: a doc test in a crate with `doctest = false` never runs"
