"""The commands' progress on stderr (`rcube.progress`, for `rcube report` and `rcube zwidth`): a
tqdm bar on a terminal, a few plain lines in logs and pipes, nothing when quiet."""

import io
import threading

from rcube import progress as P


class Terminal(io.StringIO):
    def isatty(self):
        return True


def stages(p):
    for label, stage in (("grid", "computing"), ("workspace", "computing"), ("figure a", "drawing figures"),
                         ("figure b", "drawing figures"), ("page", "writing the page")):
        p.step(label, stage=stage)
    p.finish("done in 1.0 s")


def test_a_pipe_gets_one_line_per_stage_and_the_last_message():
    out = io.StringIO()
    stages(P.Progress(5, stream=out, name="rcube report"))
    lines = out.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines[:3]] == [
        "rcube report: computing", "rcube report: drawing figures", "rcube report: writing the page"]
    assert lines[0].startswith("rcube report: computing (20%, ") and lines[2].startswith("rcube report: writing the page (100%, ")
    assert lines[3] == "rcube report: done in 1.0 s" and len(lines) == 4
    assert "\r" not in out.getvalue()


def test_without_stages_a_pipe_gets_a_line_at_each_quarter():
    out = io.StringIO()
    p = P.Progress(28, out, True, name="rcube zwidth")
    for k in range(28):
        p.step(f"job {k}")
    p.finish()
    lines = out.getvalue().splitlines()
    assert [line.split(" (")[0] for line in lines] == [f"rcube zwidth: {n}/28" for n in (7, 14, 21, 28)]
    assert lines[0].endswith(", job 6") and lines[-1].endswith(", job 27")


def test_a_terminal_gets_a_tqdm_bar_redrawn_in_place():
    out, threads = Terminal(), threading.active_count()
    stages(P.Progress(5, stream=out, name="rcube report"))
    assert threading.active_count() == threads  # no monitor thread: the report's drawing may fork
    text = out.getvalue()
    assert "\r" in text and "rcube report: 100%|" in text and "5/5" in text and "done in 1.0 s" in text
    assert text.endswith("\n") and "rcube report: computing (" not in text


def test_quiet_writes_nothing_and_still_counts():
    for stream in (io.StringIO(), Terminal()):
        p = P.Progress(5, stream=stream, enabled=False)
        stages(p)
        assert stream.getvalue() == "" and p.done_steps == 5
    null = P.NullProgress()
    stages(null)
    assert null.done_steps == 1


def test_without_tqdm_a_terminal_gets_the_plain_lines(monkeypatch):
    monkeypatch.setattr(P, "_tqdm", lambda: None)
    out = Terminal()
    stages(P.Progress(5, stream=out, name="rcube report"))
    assert out.getvalue().splitlines()[0].startswith("rcube report: computing (20%, ") and "\r" not in out.getvalue()


def test_steps_from_several_threads_are_all_counted():
    out = io.StringIO()
    p = P.Progress(400, stream=out, name="rcube zwidth")
    threads = [threading.Thread(target=lambda: [p.step("x") for _ in range(100)]) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert p.done_steps == 400 and len(out.getvalue().splitlines()) == 4
