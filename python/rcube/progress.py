"""Progress on stderr, the one helper of the commands that take a while (`rcube report`, `rcube
zwidth`): a tqdm bar on a terminal; elsewhere (logs, pipes) a few plain lines, one per stage, or
at each quarter of the work when there are no stages; nothing when asked to be quiet.

tqdm comes with the `report` extra; without it (a plain install running `rcube zwidth`) a
terminal gets the plain lines too."""

from __future__ import annotations

import sys
import threading
import time


def _tqdm():
    """tqdm's bar without its monitor thread (a report forks processes to draw only where no
    other thread runs), or None when tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None

    class Bar(tqdm):
        monitor_interval = 0

    return Bar


class Progress:
    """`total` steps of the work called `name` ("rcube report"), on `stream` (stderr).
    `step(label, stage=None)` advances by one (from any thread); `finish(message)` ends the bar,
    or writes the message as a last line. `enabled=False`: nothing is written; `bar` forces the
    bar on (or off) whatever the stream is."""

    def __init__(self, total: int, stream=None, enabled: bool = True, *, name: str = "rcube report",
                 bar: bool | None = None):
        self.total = max(int(total), 1)
        self.name = name
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.done_steps = 0
        self.t0 = time.perf_counter()
        self._stage = None
        self._quarter = 0
        self._lock = threading.Lock()
        tty = bool(getattr(self.stream, "isatty", lambda: False)())
        tqdm = _tqdm() if enabled and (tty if bar is None else bar) else None
        self._bar = None if tqdm is None else tqdm(
            total=self.total, desc=name, file=self.stream, leave=True, dynamic_ncols=True, mininterval=0.1,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} {elapsed}{postfix}")

    def step(self, label: str = "", stage: str | None = None) -> None:
        with self._lock:
            self.done_steps = min(self.done_steps + 1, self.total)
            if not self.enabled:
                return
            if self._bar is not None:
                self._bar.set_postfix_str(label[:40], refresh=False)
                self._bar.update(1)
                return
            frac = self.done_steps / self.total
            if stage is not None:
                if stage == self._stage:
                    return
                self._stage = stage
                line = f"{stage} ({frac:.0%}, {self._elapsed()})"
            else:
                quarter = 4 * self.done_steps // self.total
                if quarter == self._quarter:
                    return
                self._quarter = quarter
                line = f"{self.done_steps}/{self.total} ({frac:.0%}, {self._elapsed()})" + (f", {label}" if label else "")
            self._line(line)

    def finish(self, message: str = "") -> None:
        with self._lock:
            if not self.enabled:
                return
            if self._bar is not None:
                self._bar.set_postfix_str(message[:40], refresh=False)
                self._bar.update(self._bar.total - self._bar.n)
                self._bar.close()
                self._bar = None
            elif message:
                self._line(message)

    def _elapsed(self) -> str:
        return f"{time.perf_counter() - self.t0:.1f} s"

    def _line(self, text: str) -> None:
        self.stream.write(f"{self.name}: {text}\n")
        self.stream.flush()


class NullProgress(Progress):
    """Progress that writes nothing."""

    def __init__(self):
        super().__init__(1, enabled=False)
