"""The transition store keeps every complete sample, whatever happened to its file."""

import json
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest

from olfc.design import get_design
from olfc.learning.store import SCHEMA_VERSION, StoreError, StoreWarning, TransitionStore

JOINT_NAMES, MUSCLE_NAMES = get_design().joint_names, get_design().muscle_names


def _sample(rng, scale=0.01):
    return rng.normal(0, 0.3, 5), rng.normal(0, 0.3, 5), rng.normal(0, scale, 10), rng.uniform(0, 50, 10)


def _fill(path, rng, n):
    store = TransitionStore(0.1, path)
    samples = [_sample(rng) for _ in range(n)]
    for s in samples:
        assert store.add(*s)
    return store, samples


def _lines(path):
    return path.read_text().split("\n")


def test_header_records_schema_names_and_units(tmp_path):
    path = tmp_path / "sub" / "store.jsonl"
    TransitionStore(0.1, path)
    header = json.loads(_lines(path)[0])
    assert header["olfc_transition_store"] == SCHEMA_VERSION
    assert header["joint_names"] == list(JOINT_NAMES) and header["muscle_names"] == list(MUSCLE_NAMES)
    assert header["units"] == {"theta": "rad", "theta_next": "rad", "delta_length": "m", "tension": "N"}


def test_header_of_another_body_or_version_is_refused(tmp_path):
    path = tmp_path / "store.jsonl"
    TransitionStore(0.1, path)
    header = json.loads(_lines(path)[0])
    for key, value, message in (
        ("olfc_transition_store", 99, "schema version 99"),
        ("muscle_names", ["a"] * 10, "muscle_names"),
    ):
        path.write_text(json.dumps({**header, key: value}) + "\n")
        with pytest.raises(StoreError, match=message):
            TransitionStore(0.1, path)


def test_hand_cut_last_line_is_truncated_before_the_next_write(tmp_path, rng):
    """Resume after a cut line: the tail is cut off the file, new samples land on their own line."""
    path = tmp_path / "store.jsonl"
    _, samples = _fill(path, rng, 6)
    text = path.read_text()
    path.write_text(text[: len(text) - 25])  # the last line cut in the middle by hand
    with pytest.warns(StoreWarning, match=r"store.jsonl:7: cut-off last line"):
        resumed = TransitionStore(0.1, path)
    assert len(resumed) == 5 and resumed.dropped_lines == 1
    assert path.read_text().endswith("\n")
    more = [_sample(rng) for _ in range(3)]
    for s in more:
        assert resumed.add(*s)
    again = TransitionStore(0.1, path)
    assert len(again) == 8 and again.dropped_lines == 0 and again.corrupt_lines == []
    want = np.array([s[2] for s in samples[:5] + more])
    np.testing.assert_allclose(again.batch().delta_length, want)


def test_last_sample_without_its_newline_is_kept(tmp_path, rng):
    path = tmp_path / "store.jsonl"
    _fill(path, rng, 4)
    path.write_text(path.read_text()[:-1])
    resumed = TransitionStore(0.1, path)
    assert len(resumed) == 4 and resumed.dropped_lines == 0
    resumed.add(*_sample(rng))
    assert len(TransitionStore(0.1, path)) == 5


def test_corrupt_middle_lines_are_skipped_counted_and_named(tmp_path, rng):
    path = tmp_path / "store.jsonl"
    _, samples = _fill(path, rng, 5)
    lines = _lines(path)
    lines[2] = "garbage {"  # line 3: the second sample
    lines[4] = lines[4][:10] + "\xff\xfe" + lines[4][10:]  # line 5: bytes that are not a sample
    raw = "\n".join(lines).encode("utf-8").replace("\xff\xfe".encode(), b"\xff\xfe")
    path.write_bytes(raw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        store = TransitionStore(0.1, path)
    messages = [str(w.message) for w in caught if issubclass(w.category, StoreWarning)]
    assert any("store.jsonl:3:" in m for m in messages) and any("store.jsonl:5:" in m for m in messages)
    assert store.corrupt_lines == [3, 5] and len(store) == 3
    np.testing.assert_allclose(store.batch().tension, np.array([samples[i][3] for i in (0, 2, 4)]))


def test_non_finite_and_too_long_samples_are_rejected_on_load(tmp_path, rng):
    path = tmp_path / "store.jsonl"
    _fill(path, rng, 3)
    th, th2, _, f = _sample(rng)
    with open(path, "a") as fh:
        fh.write(
            json.dumps(
                {"theta": th.tolist(), "theta_next": th2.tolist(), "delta_length": [0.04] * 10, "tension": f.tolist()}
            )
            + "\n"
        )  # ‖Δl‖ = 126 mm
        fh.write(
            '{"theta": [NaN, 0, 0, 0, 0], "theta_next": [0, 0, 0, 0, 0], "delta_length": '
            '[0, 0, 0, 0, 0, 0, 0, 0, 0, 0], "tension": [0, 0, 0, 0, 0, 0, 0, 0, 0, Infinity]}\n'
        )
    with pytest.warns(StoreWarning, match="NaN/inf"):
        store = TransitionStore(0.1, path)
    assert len(store) == 3 and store.rejected_on_load == [5, 6]
    assert np.all(np.isfinite(store.batch().theta))


def test_store_errors_are_store_errors(tmp_path, rng):
    (tmp_path / "folder.jsonl").mkdir()
    with pytest.raises(StoreError, match="folder"):
        TransitionStore(0.1, tmp_path / "folder.jsonl")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(StoreError, match="cannot open"):
        TransitionStore(0.1, blocker / "store.jsonl")
    store = TransitionStore(0.1)
    with pytest.raises(StoreError, match="delta_length must hold 10"):
        store.add(np.zeros(5), np.zeros(5), np.zeros(3), np.zeros(10))
    with pytest.raises(StoreError, match="theta must be numeric"):
        store.add("abc", np.zeros(5), np.zeros(10), np.zeros(10))
    for bad in (0.0, -1.0, float("nan"), "x"):
        with pytest.raises(StoreError, match="c_length"):
            TransitionStore(bad)


def test_take_is_the_same_as_batch_indexing(rng):
    store = TransitionStore(0.1)
    for _ in range(40):  # past the first growth of the arrays
        store.add(*_sample(rng))
    idx = np.array([0, 17, 39, 3])
    part, whole = store.take(idx), store.batch()
    for k in ("theta", "theta_next", "delta_length", "tension"):
        np.testing.assert_array_equal(getattr(part, k), getattr(whole, k)[idx])
    with pytest.raises(StoreError, match="out of range"):
        store.take([40])


_WRITER = """
import sys
import numpy as np
from olfc.learning.store import TransitionStore

store = TransitionStore(0.1, sys.argv[1])
rng = np.random.default_rng(int(sys.argv[2]))
while True:
    store.add(rng.normal(0, 0.3, 5), rng.normal(0, 0.3, 5), rng.normal(0, 0.01, 10), rng.uniform(0, 50, 10))
"""


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs kill -9")
def test_kill_9_of_a_writer_loses_no_complete_sample(tmp_path):
    """A writer killed at random points: every complete line is loaded, and writing goes on cleanly."""
    path = tmp_path / "store.jsonl"
    rng = np.random.default_rng(3)
    for run in range(3):
        proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(path), str(run)])
        start = time.monotonic()
        wanted = 20 * (run + 1) + 1  # complete samples plus the header line
        while time.monotonic() - start < 30 and (not path.exists() or path.read_bytes().count(b"\n") < wanted):
            time.sleep(0.02)
        time.sleep(float(rng.uniform(0, 0.05)))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        data = path.read_bytes()
        complete = [ln for ln in data.split(b"\n")[1:-1] if ln.strip()]  # after the header, before the tail
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StoreWarning)
            store = TransitionStore(0.1, path)
        assert len(store) == len(complete) >= 20 * (run + 1)
        assert store.corrupt_lines == []
        np.testing.assert_allclose(store.batch().theta[-1], json.loads(complete[-1])["theta"])
    assert store.add(np.zeros(5), np.zeros(5), np.zeros(10), np.zeros(10))
    assert len(TransitionStore(0.1, path)) == len(store)


def test_benchmark_command_prints_one_line_per_size(capsys):
    from olfc.learning.benchmark import main

    assert main(["20", "200", "--calls", "5"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("store      20 samples: online update") and out[1].startswith("store     200 samples")
    assert out[2].startswith("ratio 200 / 20 samples: ")
    assert main(["0"]) == 2


@pytest.mark.parametrize("tail", [b"\x0b", b" ", b"\t\x0c"])
def test_whitespace_after_the_last_newline_is_cut_before_the_next_write(tmp_path, rng, tail):
    path = tmp_path / "store.jsonl"
    _fill(path, rng, 2)
    path.write_bytes(path.read_bytes() + tail)
    store = TransitionStore(0.1, path)
    assert store.add(*_sample(rng))
    again = TransitionStore(0.1, path)
    assert len(again) == 3 and again.corrupt_lines == []


def test_a_header_without_its_newline_stays_a_header(tmp_path, rng):
    path = tmp_path / "store.jsonl"
    TransitionStore(0.1, path)
    path.write_text(path.read_text().rstrip("\n"))
    store = TransitionStore(0.1, path)
    assert store.add(*_sample(rng))
    again = TransitionStore(0.1, path)
    assert len(again) == 1 and again.corrupt_lines == [] and json.loads(_lines(path)[0])["olfc_transition_store"] == 1
