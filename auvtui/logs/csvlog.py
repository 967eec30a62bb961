"""CSV logs: a header row naming the columns, ``#`` comment lines, the delimiter sniffed.

Numbers are parsed by pyarrow's CSV reader when it is installed (``auvtui[fast-csv]``; about
twice numpy's speed, the same correctly rounded values) and the file is plain (a delimiter, no
comment or quote character among the rows), else by numpy's C reader (:func:`numpy.loadtxt`),
which also parses any file pyarrow refuses, so a bad value is named with its file line by one
code path. Only the columns that are used are converted: extra columns (even text ones) are
ignored.
"""

from __future__ import annotations

import importlib.util
import io
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..errors import InputError
from .channels import CANONICAL
from .guard import check_regular
from .raw import RawLog, Series, row_locator

_SNIFF_BYTES = 1 << 16
MAX_HEAD_BYTES = 64 << 20  # a comment preamble and header row longer than this are refused
_DELIMITERS = (",", ";", "\t", "|")
_ALLOWED_HEADER = "a header row naming the columns, e.g. t,u,v,w,p,q,r,phi,theta,psi,dr,ds,db"


def looks_binary(head: bytes) -> bool:
    """A NUL byte, or more than 1 % control characters, in the first bytes (a Latin-1 degree sign
    in a comment is text)."""
    if b"\x00" in head:
        return True
    control = len(head) - len(head.translate(None, _CONTROL_BYTES))
    return control > max(2, len(head) // 100)


#: the control characters of :func:`looks_binary`: below TAB and between CR and space
_CONTROL_BYTES = bytes(b for b in range(32) if b < 9 or b > 13)


def column_major(a: np.ndarray, rows: int = 1024) -> np.ndarray:
    """A Fortran-ordered copy, made in blocks of rows that stay in the cache (3x faster than
    numpy.asfortranarray on a 1e6 x 16 array)."""
    out = np.empty(a.shape, order="F")
    for i in range(0, a.shape[0], rows):
        out[i : i + rows] = a[i : i + rows]
    return out


def _decode(line: bytes) -> str:
    """UTF-8 (a BOM dropped), else Latin-1: names may be either, numbers are ASCII."""
    if line.startswith(b"\xef\xbb\xbf"):
        line = line[3:]
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError:
        text = line.decode("latin-1")
    return text.rstrip("\r")


def _sniff_delimiter(header: str, data_line: str | None) -> str | None:
    """The delimiter of the header row (None: runs of whitespace)."""
    best, best_n = None, 0
    for d in _DELIMITERS:
        n = header.count(d)
        if n > best_n and (data_line is None or data_line.count(d) == n):
            best, best_n = d, n
    if best is None:
        for d in _DELIMITERS:  # data lines disagree: trust the header alone
            n = header.count(d)
            if n > best_n:
                best, best_n = d, n
    return best


def _split_header(header: str, delimiter: str | None) -> list[str]:
    parts = header.split(delimiter) if delimiter else header.split()
    return [p.strip().strip('"').strip("'").strip() for p in parts]


def universal_lines(blob: bytes) -> bytes:
    """``blob`` with CRLF and lone CR line ends as LF (what numpy's text reader splits on)."""
    if b"\r" not in blob:
        return blob
    return blob.replace(b"\r\n", b"\n").replace(b"\r", b"\n")


def _header_index(lines: list[str]) -> int | None:
    for i, line in enumerate(lines):
        s = line.strip()
        if s and not s.startswith("#"):
            return i
    return None


def read_head(path: Path, size: int) -> tuple[bytes, bool]:
    """(the file's first bytes, whether they are all of it): at least _SNIFF_BYTES, more until
    they hold the header row and a data row after it (a long comment preamble, a very long
    header), at most MAX_HEAD_BYTES."""
    with open(path, "rb") as f:
        head = f.read(_SNIFF_BYTES)
        while len(head) < size and len(head) < MAX_HEAD_BYTES:
            lines = universal_lines(head).split(b"\n")[:-1]  # complete lines only
            text = [_decode(line) for line in lines]
            k = _header_index(text)
            if k is not None and any(ln.strip() and not ln.lstrip().startswith("#") for ln in text[k + 1 :]):
                break
            more = f.read(min(len(head), MAX_HEAD_BYTES - len(head)))
            if not more:
                break
            head += more
    return head, len(head) >= size


@dataclass(frozen=True)
class CsvLayout:
    """A CSV log's layout, from its head alone: where the header is, the names, the delimiter,
    the channels mapped to columns."""

    size: int  # bytes
    header_idx: int  # 0-based line of the header row
    names: list[str]
    delimiter: str | None
    mapping: dict[str, str]  # channel -> column name
    seen: dict[str, int]  # column name -> index


def csv_layout(path: Path, source: str, columns: Mapping[str, str] | None) -> CsvLayout:
    """Read the head of the file: the header row, its delimiter, the channels' columns."""
    size = check_regular(path, source)
    try:
        head, whole = read_head(path, size) if size else (b"", True)
    except OSError as err:
        raise InputError(f"cannot read the log: {err.strerror or err}", source=source) from None
    if size == 0 or not head.strip():
        raise InputError("the log is empty", source=source, allowed=_ALLOWED_HEADER + " and data rows")
    if looks_binary(head[:_SNIFF_BYTES]):
        raise InputError(
            "binary file, not a text CSV log",
            source=source,
            allowed="a text CSV; for MATLAB or ROS logs give format: mat or rosbag",
        )
    body = universal_lines(head)
    lines = [_decode(line) for line in body.split(b"\n")]
    if body.endswith(b"\n") or not whole:
        lines = lines[:-1]  # nothing after the last newline, or a cut line
    header_idx = _header_index(lines)
    if header_idx is None:
        if not whole:
            raise InputError(
                f"no header row in the first {len(head) >> 20} MiB (only comments or blank lines)",
                source=source,
                allowed=_ALLOWED_HEADER,
            )
        raise InputError(
            "the log has no header row and no data (only comments)", source=source, allowed=_ALLOWED_HEADER
        )
    header = lines[header_idx].lstrip("\ufeff")
    data_line = next(
        (ln for ln in lines[header_idx + 1 :] if ln.strip() and not ln.lstrip().startswith("#")), None
    )
    delimiter = _sniff_delimiter(header, data_line)
    names = _split_header(header, delimiter)
    if all(_is_number(n) for n in names if n):
        raise InputError(
            "the first row holds numbers, not column names",
            source=source,
            line=header_idx + 1,
            allowed=_ALLOWED_HEADER,
        )
    seen: dict[str, int] = {}
    for k, n in enumerate(names):
        if n in seen:
            raise InputError(
                f"column '{n}' appears twice in the header",
                source=source,
                line=header_idx + 1,
                allowed="each column named once",
            )
        seen[n] = k
    if data_line is None and whole:
        raise InputError(
            "the log has a header but no data rows",
            source=source,
            line=header_idx + 1,
            allowed="one row of numbers per sample",
        )

    mapping = map_columns(names, columns, source, line=header_idx + 1)
    if "t" not in mapping:
        have = ", ".join(n for n in names if n)[:300]
        raise InputError(
            "required channel 't' is missing (the time column)",
            source=source,
            line=header_idx + 1,
            field="t",
            allowed=f"a column named t, or columns: {{t: NAME}} with NAME one of: {have}",
        )
    return CsvLayout(size, header_idx, names, delimiter, mapping, seen)


def read_csv_log(path: Path, source: str, columns: Mapping[str, str] | None) -> RawLog:
    """Read the header, map the channels, parse the used columns at C speed (pyarrow's reader
    or numpy's, see the module docstring)."""
    lay = csv_layout(path, source, columns)
    header_idx, names, mapping, seen = lay.header_idx, lay.names, lay.mapping, lay.seen
    used = sorted({seen[col] for col in mapping.values()})
    first_line = header_idx + 2  # 1-based file line of the first data row
    capacity = fast_rows(path, lay)
    by_column = None if capacity is None else fast_columns(path, lay, used, capacity)
    if by_column is None:
        by_column = loadtxt_columns(path, source, lay, used)
    n_rows = len(by_column[used[0]])
    if n_rows == 0:
        raise InputError(
            "the log has a header but no data rows",
            source=source,
            line=header_idx + 1,
            allowed="one row of numbers per sample",
        )
    locate = row_locator(first_line, lambda: _data_line_numbers(path, header_idx + 1, n_rows))
    t_col = mapping["t"]
    t = by_column[seen[t_col]]
    series = {}
    for ch, col in mapping.items():
        if ch == "t":
            continue
        series[ch] = Series(ch, t, by_column[seen[col]], f"column '{col}'", locate)
    # keep the time column as a series too, for the checks that name it
    series_t = Series("t", t, t, f"column '{t_col}'", locate)
    raw = RawLog(
        source=source,
        format="csv",
        series=series,
        time_where=series_t.where,
        samples=n_rows,
        columns=dict(mapping),
        available=tuple(names),
    )
    raw.series = {"t": series_t, **series}
    return raw


#: bytes of a file's rows read per block, and counted per chunk (one that stays in the cache),
#: for what only numpy's reader takes
_SCAN_BLOCK = 1 << 20
_COUNT_CHUNK = 1 << 18


def _plain_rows(f: io.BufferedIOBase) -> int | None:
    """The line ends in the rest of ``f`` (LF and CR counted apart: at least its rows), or None
    when it holds a comment (``#``) or quote character (``"``). Rows without them pyarrow's
    reader splits exactly as numpy's does (blank lines and CR, CRLF or LF line ends alike).
    One buffer is read into again and again, searched with ``bytearray.find`` and its line ends
    counted by numpy in cache-sized chunks (``bytes.count`` is 3x slower)."""
    buf = bytearray(_SCAN_BLOCK)
    view = np.frombuffer(buf, dtype=np.uint8)
    hit = np.empty(_COUNT_CHUNK, dtype=bool)
    ends = 1
    while n := f.readinto(buf):
        if buf.find(b"#", 0, n) >= 0 or buf.find(b'"', 0, n) >= 0:
            return None
        marks = (10, 13) if buf.find(b"\r", 0, n) >= 0 else (10,)
        for i in range(0, n, _COUNT_CHUNK):
            chunk = view[i : min(i + _COUNT_CHUNK, n)]
            out = hit[: chunk.size]
            for mark in marks:
                np.equal(chunk, mark, out=out)
                ends += int(np.count_nonzero(out))
    return ends


def _skip_header(f: BinaryIO, lay: CsvLayout) -> bool:
    """``f`` moved past the header row; False for a CR-only header (numpy's reader)."""
    for _ in range(lay.header_idx + 1):
        line = f.readline()
        if not line or (b"\r" in line and not line.endswith(b"\r\n")):
            return False
    return True


def fast_rows(path: Path, lay: CsvLayout) -> int | None:
    """None when numpy's reader parses this file, else the most rows it can hold (its line
    ends) and pyarrow's reader parses it: pyarrow is installed, the file has a delimiter, its
    header ends in LF or CRLF and its rows hold no comment or quote character (one pass over
    the file, about 0.1 s per 150 MB)."""
    if lay.delimiter is None or importlib.util.find_spec("pyarrow") is None:
        return None
    with open(path, "rb") as f:
        return _plain_rows(f) if _skip_header(f, lay) else None


def fast_columns(path: Path, lay: CsvLayout, used: list[int], capacity: int) -> dict[int, np.ndarray] | None:
    """The used columns (file column index -> float64 values) parsed by pyarrow, for a file
    :func:`fast_rows` gave at most ``capacity`` rows; None when pyarrow refuses a row (numpy's
    reader then parses the file, or names the line). Every value pyarrow accepts it parses
    as numpy does (both round correctly; the same spellings of nan and inf), so the result is
    the same to the bit. The rows are parsed in batches copied into one array per column, so
    the parse holds about one float64 per value."""
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
    except ImportError:
        return None
    names = [f"c{k}" for k in range(len(lay.names))]
    try:
        with open(path, "rb") as f:
            _skip_header(f, lay)
            reader = pacsv.open_csv(
                f,
                read_options=pacsv.ReadOptions(column_names=names),
                parse_options=pacsv.ParseOptions(delimiter=lay.delimiter, quote_char=False),
                convert_options=pacsv.ConvertOptions(
                    include_columns=[names[k] for k in used],
                    column_types={names[k]: pa.float64() for k in used},
                    null_values=[],
                    strings_can_be_null=False,
                    check_utf8=False,
                ),
            )
            out = {k: np.empty(capacity) for k in used}
            n = 0
            for batch in reader:
                m = batch.num_rows
                if n + m > capacity:
                    return None
                for k in used:
                    out[k][n : n + m] = batch.column(names[k]).to_numpy()
                n += m
    except (pa.ArrowException, OSError, ValueError):
        return None  # numpy's reader names the problem (or parses what pyarrow would not)
    return {k: v[:n] for k, v in out.items()}


def loadtxt_columns(path: Path, source: str, lay: CsvLayout, used: list[int]) -> dict[int, np.ndarray]:
    """The used columns parsed by numpy's C reader; a bad row is one InputError naming its
    file line and column."""
    header_idx, names, delimiter = lay.header_idx, lay.names, lay.delimiter
    first_line = header_idx + 2
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": refused just below
            data = np.loadtxt(
                path,
                delimiter=delimiter,
                skiprows=header_idx + 1,
                usecols=used,
                comments="#",
                quotechar='"',
                ndmin=2,
                dtype=np.float64,
                encoding="latin-1",
            )
    except ValueError as err:
        raise _parse_error(err, path, source, first_line, names, used, delimiter) from None
    except MemoryError:
        raise InputError("not enough memory to read the log", source=source) from None
    except OSError as err:
        raise InputError(f"cannot read the log: {err.strerror or err}", source=source) from None
    # column-major: every later pass reads one channel; on row-major columns each pass costs 10x
    data = column_major(data)
    return {k: data[:, j] for j, k in enumerate(used)}


def map_columns(
    names: list[str], columns: Mapping[str, str] | None, source: str, line: int | None = None
) -> dict[str, str]:
    """canonical channel -> file column: ``columns:`` first, then canonical header names."""
    available = set(names)
    mapping: dict[str, str] = {}
    columns = dict(columns or {})
    for ch, col in columns.items():
        if col not in available:
            shown = ", ".join(n for n in names if n)[:300]
            raise InputError(
                f"unknown column '{col}' in columns: {ch}",
                source=source,
                line=line,
                field=f"columns.{ch}",
                allowed=f"a column of the header: {shown}",
            )
        mapping[ch] = col
    taken = set(mapping.values())
    lower: dict[str, list[str]] = {}
    for n in names:
        lower.setdefault(n.lower(), []).append(n)
    for ch in CANONICAL:
        if ch in mapping:
            continue
        if ch in available and ch not in taken:
            mapping[ch] = ch
        elif len(lower.get(ch, [])) == 1 and lower[ch][0] not in taken:
            mapping[ch] = lower[ch][0]
    return mapping


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _data_line_numbers(path: Path, skip: int, n_rows: int) -> np.ndarray | None:
    """File line numbers of the data rows when comments or blank lines sit among them (None:
    data row i is line skip + 1 + i). Counting newlines is fast; lines are split only when the
    count shows that some lines were skipped."""
    with open(path, "rb") as f:
        blob = universal_lines(f.read())
    body_start = 0
    for _ in range(skip):
        body_start = blob.find(b"\n", body_start) + 1
        if body_start == 0:
            return None
    lines = blob.count(b"\n", body_start) + (0 if blob.endswith(b"\n") else 1)
    if lines == n_rows:
        return None
    body = blob[body_start:]
    numbers = [
        skip + 1 + i
        for i, ln in enumerate(body.split(b"\n"))
        if ln.strip() and not ln.lstrip().startswith(b"#")
    ]
    if n_rows < 0:
        return np.asarray(numbers, dtype=np.int64)
    return np.asarray(numbers[:n_rows], dtype=np.int64) if len(numbers) >= n_rows else None


_ROW_RE = re.compile(r"at row (\d+)(?:, column (\d+))?")


def _parse_error(
    err: ValueError,
    path: Path,
    source: str,
    first_line: int,
    names: list[str],
    used: list[int],
    delimiter: str | None,
) -> InputError:
    """numpy's parse error as one line naming the file line and the column.

    numpy counts data rows from 0 in conversion errors and from 1 in field-count errors, and
    names the file's column from 1."""
    msg = str(err)
    m = _ROW_RE.search(msg)
    short = "number of columns changed" in msg or "invalid column index" in msg
    line = None
    column = None
    if m:
        row = int(m.group(1)) - (1 if short else 0)
        lines = _data_line_numbers(path, first_line - 1, -1)
        line = int(lines[row]) if lines is not None and row < lines.size else first_line + row
        if m.group(2) and 0 < int(m.group(2)) <= len(names):
            column = f"column '{names[int(m.group(2)) - 1]}'"
    allowed_fields = f"{len(names)} fields per row like the header, separated by {_delim_name(delimiter)}"
    if short:
        n = re.search(r"from (\d+) to (\d+)", msg) or re.search(r"with (\d+) columns", msg)
        got = f"{n.groups()[-1]} fields" if n else "a different number of fields"
        return InputError(f"row has {got}", source=source, line=line, allowed=allowed_fields)
    bad = re.search(r"could not convert string '(.*?)'", msg)
    if bad is None:
        return InputError(
            f"cannot read the numbers: {msg.rstrip('.')}", source=source, line=line, allowed=allowed_fields
        )
    value = bad.group(1)
    what = "empty value" if value == "" else f"'{value[:40]}' is not a number"
    return InputError(
        what, source=source, line=line, field=column, allowed="decimal numbers with '.' as the decimal point"
    )


def _delim_name(d: str | None) -> str:
    return {",": "commas", ";": "semicolons", "\t": "tabs", "|": "bars", None: "whitespace"}[d]
