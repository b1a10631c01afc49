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
