"""CSV numbers parsed by pyarrow's reader (when installed and the file is plain) and by numpy's:
the same values to the bit, every file pyarrow does not take read by numpy's, bad values named
with their file line by one code path."""

from __future__ import annotations

import numpy as np
import pytest
from logs_helpers import signals, write_csv

import auvtui.logs.csvlog as csvlog
from auvtui.errors import InputError
from auvtui.logs import read_log

pytest.importorskip("pyarrow")

# spellings both parsers accept, with the value numpy gives (typed, not computed by either)
TOKENS = {
    "1.5": 1.5,
    " 1.5": 1.5,
    "+1.5": 1.5,
    ".5": 0.5,
    "5.": 5.0,
    "1E+05": 1e5,
    "-0": -0.0,
    "00012": 12.0,
    "4.9e-324": 5e-324,
    "1e-400": 0.0,
    "2.2250738585072011e-308": 2.225073858507201e-308,
    "0.1000000000000000055511151231257827": 0.1,
    "9007199254740993": 9007199254740992.0,
    "1.7976931348623157e308": 1.7976931348623157e308,
    "1e400": np.inf,
    "-Infinity": -np.inf,
    "NaN": np.nan,
}


def _columns(path, monkeypatch, fast: bool) -> dict[str, np.ndarray]:
    """channel -> values as read_csv_log gives them, with pyarrow's parser or numpy's."""
    if not fast:
        monkeypatch.setattr(csvlog, "fast_rows", lambda *a: None)
    raw = csvlog.read_csv_log(path, str(path), None)
    monkeypatch.undo()
    return {ch: s.values for ch, s in raw.series.items()}


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.int64)


def test_both_parsers_give_the_same_bits(tmp_path, monkeypatch):
    cols = signals(n=400, dt=0.05)
    path = write_csv(tmp_path / "log.csv", cols, fmt="{:.17g}", extra={"note": ["x y"] * 400})
    lines = path.read_text().splitlines()
    names = lines[0].split(",")
    iv = names.index("v")
    for k, token in enumerate(TOKENS):  # every spelling in column v, one row each
        cells = lines[1 + 3 * k].split(",")
        cells[iv] = token
        lines[1 + 3 * k] = ",".join(cells)
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())  # CRLF, as Windows loggers write
    lay = csvlog.csv_layout(path, str(path), None)
    assert csvlog.fast_rows(path, lay) is not None
    fast = _columns(path, monkeypatch, True)
    slow = _columns(path, monkeypatch, False)
    assert fast.keys() == slow.keys() and len(fast) == 13
    for ch in fast:
        assert np.array_equal(_bits(fast[ch]), _bits(slow[ch])), ch
    v = fast["v"]
    for k, (token, value) in enumerate(TOKENS.items()):
        got = v[3 * k]
        assert (np.isnan(got) and np.isnan(value)) or _bits(np.array([got])) == _bits(np.array([value])), (
            token
        )


def test_a_plain_file_goes_to_pyarrow(tmp_path, monkeypatch):
    path = write_csv(tmp_path / "log.csv", signals(n=200, dt=0.05))
    called = []
    real = csvlog.loadtxt_columns
    monkeypatch.setattr(csvlog, "loadtxt_columns", lambda *a: called.append(1) or real(*a))
    read_log(path)
    assert called == []  # numpy's reader not needed


@pytest.mark.parametrize(
    "change",
    [
        # a text column first, and a comment line whose other fields are numbers
        lambda lines: (
            [f"note,{lines[0]}"]
            + [f"x,{ln}" for ln in lines[1:5]]
            + ["# c," + ",".join(["1"] * 13)]
            + [f"x,{ln}" for ln in lines[5:]]
        ),
        lambda lines: lines[:7] + [",".join(f'"{c}"' for c in lines[7].split(","))] + lines[8:],
        lambda lines: [ln.replace(",", " ") for ln in lines],  # whitespace-delimited
        lambda lines: lines[:9] + [lines[9] + ",7"] + lines[10:],  # a row with one field more
    ],
    ids=["comment", "quote", "whitespace", "ragged"],
)
def test_what_pyarrow_does_not_take_numpy_reads(tmp_path, monkeypatch, change):
    cols = signals(n=200, dt=0.05)
    path = write_csv(tmp_path / "log.csv", cols)
    path.write_text("\n".join(change(path.read_text().splitlines())) + "\n")
    called = []
    real = csvlog.loadtxt_columns
    monkeypatch.setattr(csvlog, "loadtxt_columns", lambda *a: called.append(1) or real(*a))
    try:
        raw = csvlog.read_csv_log(path, str(path), None)
    except InputError as exc:  # the ragged row: numpy's reader names the line
        assert "log.csv:10: row has 14 fields" in str(exc)
    else:
        assert raw.samples == 200 and np.array_equal(raw.series["t"].values, cols["t"])
    assert called == [1]


@pytest.mark.parametrize(
    ("bad", "text"),
    [("1.2.3", "'1.2.3' is not a number"), ("", "empty value"), ("NA", "'NA' is not a number")],
)
def test_a_bad_value_is_named_with_its_line_whichever_parser_tried(tmp_path, bad, text):
    cols = signals(n=200, dt=0.05)
    path = write_csv(tmp_path / "log.csv", cols)
    lines = path.read_text().splitlines()
    cells = lines[42].split(",")
    cells[3] = bad
    lines[42] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_log(path)
    assert f"log.csv:43: column 'w': {text}" in str(err.value)


def test_without_pyarrow_numpy_reads(tmp_path, monkeypatch):
    path = write_csv(tmp_path / "log.csv", signals(n=200, dt=0.05))
    monkeypatch.setattr(csvlog.importlib.util, "find_spec", lambda name, *a: None)
    lay = csvlog.csv_layout(path, str(path), None)
    assert csvlog.fast_rows(path, lay) is None
    assert read_log(path).records[0].n > 100


@pytest.mark.parametrize("block", [64, 100, 1000, 1 << 20])
def test_the_plain_row_scan_counts_every_line_end_across_blocks(tmp_path, monkeypatch, block):
    """fast_rows reads the rows block by block and counts LF and CR in chunks: the count (at
    least the rows, what pyarrow's batches are copied into) is the file's, whatever the block
    and chunk sizes; a comment or quote character anywhere, even in the last block, sends the
    file to numpy's reader."""
    monkeypatch.setattr(csvlog, "_SCAN_BLOCK", block)
    monkeypatch.setattr(csvlog, "_COUNT_CHUNK", 16)
    path = write_csv(tmp_path / "log.csv", signals(n=120, dt=0.05))
    header, _, body = path.read_bytes().partition(b"\n")
    rows = body.split(b"\n")
    variants = {
        "lf": body,
        "crlf": body.replace(b"\n", b"\r\n"),
        "cr": body.replace(b"\n", b"\r"),
        "mixed, blank lines, no last end": b"\r\n".join(rows[:40])
        + b"\n\n"
        + b"\r".join(rows[40:]).rstrip(b"\r"),
        "blank lines between rows": b"\n\n\n".join(rows[:-7]) + b"\n",
        "blank lines at the end": body + b"\n" * 301,
    }
    for name, text in variants.items():
        path.write_bytes(header + b"\n" + text)
        lay = csvlog.csv_layout(path, str(path), None)
        assert csvlog.fast_rows(path, lay) == text.count(b"\n") + text.count(b"\r") + 1, name
    for mark in (b"#", b'"'):
        path.write_bytes(header + b"\n" + body[:-30] + mark + body[-30:])
        assert csvlog.fast_rows(path, csvlog.csv_layout(path, str(path), None)) is None
