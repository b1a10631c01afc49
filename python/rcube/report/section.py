"""What a report section declares, so that a section is one module and the registry
(`rcube.report.registry`) can assemble the computations, results.json, the figures and the
page from the declarations alone: adding a section never touches the other sections."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class KeyGroup:
    """Consecutive keys of one group share a row of the page's results.json table: their names,
    and `text` with "{}" replaced by their meanings joined by `sep`."""

    text: str
    sep: str = ", "

    def row(self, meanings: list[str]) -> str:
        return self.text.format(self.sep.join(meanings))


#: The sections' own details (a row for workspace, statics and dynamics).
DETAILS = KeyGroup("section details ({})")


@dataclass(frozen=True)
class Key:
    """A top-level key of results.json and what it holds (the page's results.json table).
    Headline keys come first in the file and in the table, before every section's details."""

    name: str
    meaning: str
    headline: bool = False
    group: KeyGroup | None = None


@dataclass(frozen=True)
class Figure:
    """A figure of the report: `name`.png and `name`.svg, drawn by `draw(S)` from the computed
    sections S (`rcube.report.compute`), a matplotlib figure that the registry saves and closes."""

    name: str
    caption: str
    draw: Callable


@dataclass(frozen=True)
class Section:
    """One section of the report.

    name      the key of its entry {"results", "data"} in compute()'s output and in timing_s
    title     the page heading (HTML); numbered in page order unless `numbered` is False, or
              an h3 under the numbered heading `part` shared by consecutive sections
    analyse   analyse(dev, *needs) -> {"results": JSON-ready values, "data": arrays for the
              figures}; None for a section that computes nothing (its results come from others')
    needs     what analyse takes after the device: "grid" (`common.grid`) or earlier sections'
              names (their {"results", "data"})
    input     instead of a computation, the name of an optional input of compute() (the
              session: a recording) that analyse(dev, value) presents; not timed, no progress
              step, and the whole section is left out when the input is not given
    results   results(r) -> its top-level results.json entries, r = every section's results by
              name; by default its own results under its own name (if it declares that key)
    keys      the top-level results.json keys it writes, in order, with their meanings
    figures   its figures, in drawing order
    html      html(R, fig) -> its page fragment (after the heading) from results.json R alone,
              fig(name) the <figure> of a declared figure; "" or None: nothing on the page
    """

    name: str
    title: str
    analyse: Callable | None = None
    needs: tuple[str, ...] = ()
    input: str | None = None
    results: Callable[[dict], dict] | None = None
    keys: tuple[Key, ...] = ()
    figures: tuple[Figure, ...] = ()
    html: Callable[..., str] | None = None
    part: str | None = None
    numbered: bool = True

    def entries(self, r: dict) -> dict:
        """Its top-level results.json entries from every section's results `r`."""
        if self.results is not None:
            return self.results(r)
        return {self.name: r[self.name]} if any(k.name == self.name for k in self.keys) else {}
