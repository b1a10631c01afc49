"""Hypothesis on the inputs the Python side reads before the runtime does: `--set KEY=VALUE`
specs, `rcube.Session`'s keywords, device files, recordings (bytes flipped, cut, inserted) and
every service payload the client decodes. Each either loads or is refused with a ValueError (or
an OSError for a file) whose message names what it refuses: never another exception, never a
traceback from inside. The Rust side's own targets are proptest's
(crates/runtime/tests/integration/fuzz.rs, crates/service/tests/service.rs).

`make test` runs a fixed, derandomised corpus; `RCUBE_HYPOTHESIS_EXAMPLES=N` (as `make bench`
sets it) runs N random examples a target."""

from __future__ import annotations

import functools
import json
import os
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rcube
from rcube import schema
from rcube.client import TYPES, decode
from rcube.commands import settings_option
from rcube.session import KEYWORDS, read_recording
from rcube.teleop import record as teleop_record

EXAMPLES = int(os.environ.get("RCUBE_HYPOTHESIS_EXAMPLES", "120"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                derandomize="RCUBE_HYPOTHESIS_EXAMPLES" not in os.environ,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

DEV = rcube.Device.prototype()
LEAVES = sorted(path for path, _ in schema.leaves(schema.load(DEV)))
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.text(max_size=16),
    st.booleans(),
    st.none(),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(min_value=-5, max_value=5), max_size=2),
)


def one_line(e: BaseException) -> str:
    m = str(e)
    assert m and "Traceback" not in m, repr(e)
    return m


@FUZZ
@given(st.lists(st.tuples(st.sampled_from(LEAVES) | st.text(max_size=12),
                          st.text(max_size=24) | VALUES.map(lambda v: json.dumps(v, allow_nan=True))), max_size=4))
def test_set_specs_load_or_are_refused_by_key(specs):
    texts = [f"{k}={v}" for k, v in specs]
    try:
        changes = settings_option(texts)
        schema.check(DEV, changes)
    except schema.SettingError as e:
        assert one_line(e).startswith(f"{e.key} = "), e
    except ValueError as e:
        assert "--set" in one_line(e), e


@FUZZ
@given(st.sampled_from(sorted(KEYWORDS)), VALUES)
def test_session_keywords_load_or_are_refused_by_name(keyword, value):
    try:
        s = rcube.Session(DEV, **({"duration": 0.01, "rate": 1000} | {keyword: value}))
        schema.check(DEV, {k: v for k, v in s.runtime_config(realtime=False).items() if k != "metadata"})
    except schema.SettingError as e:
        assert one_line(e).startswith(f"{e.key} = "), e
    except ValueError as e:
        one_line(e)
    except OSError as e:      # a file named by the value (a playback, a record) that is not there
        assert str(value) in one_line(e), e


PROTOTYPE = rcube.Device.prototype_toml()
LINES = PROTOTYPE.splitlines()


@FUZZ
@given(st.lists(st.tuples(st.integers(min_value=0, max_value=len(LINES) - 1),
                          st.sampled_from(["drop", "number", "text", "dup"]),
                          st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=12))),
                min_size=1, max_size=4))
def test_device_files_load_or_are_refused_naming_the_file(edits):
    lines = list(LINES)
    for i, how, text in edits:
        i %= len(lines)
        key = lines[i].split("=", 1)[0].strip()
        if how == "drop":
            lines.pop(i)
        elif how == "number" and "=" in lines[i]:
            lines[i] = f"{key} = {text}"
        elif how == "text":
            lines[i] = lines[i] + text
        else:
            lines.insert(i, lines[i])
        if not lines:
            lines = [""]
    try:
        rcube.Device.from_toml_str("\n".join(lines), "fuzz.toml")
    except ValueError as e:
        assert one_line(e).startswith("fuzz.toml: "), e


@functools.cache
def recording_bytes() -> bytes:
    """A short recording (a wall pushed, 30 ticks), made once."""
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "small.mcap"
        rcube.Session(DEV, scene="wall", hand="push", duration=0.03, rate=1000, record=p,
                      keep_telemetry=False).run(realtime=False)
        return p.read_bytes()


@FUZZ
@given(data=st.data())
def test_damaged_recordings_read_up_to_the_damage_or_are_refused_naming_the_file(data):
    b = bytearray(recording_bytes())
    for _ in range(data.draw(st.integers(min_value=1, max_value=4))):
        how = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        i = data.draw(st.integers(min_value=0, max_value=len(b) - 1)) if b else 0
        if how == "flip" and b:
            b[i] ^= data.draw(st.integers(min_value=1, max_value=255))
        elif how == "cut":
            del b[i:]
        else:
            b[i:i] = data.draw(st.binary(min_size=1, max_size=16))
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "damaged.mcap"
        p.write_bytes(bytes(b))
        for read in (read_recording, teleop_record.read):
            try:
                read(str(p))
            except (ValueError, OSError) as e:
                assert str(p) in one_line(e), e


@FUZZ
@given(st.sampled_from(sorted(TYPES)) | st.text(max_size=12),
       st.binary(max_size=160) | st.integers(min_value=1, max_value=200_000).map(lambda n: b"[" * n))
def test_every_payload_decodes_or_is_refused(suffix, payload):
    try:
        assert isinstance(decode(suffix, payload), dict)
    except ValueError as e:
        one_line(e)
