"""Hostile log files: a generator of corrupt, truncated and malicious CSV, MATLAB v5 / v7.3 and
ROS 1 / ROS 2 bag logs, each read as a session would read it. Every case must end with a
summary (exit 0) or one InputError line naming the file (exit 2): never another exception
(an internal error), a hang, a traceback or a stray line on stderr (numpy warnings, HDF5
diagnostics). The classes the libraries raise on corrupt files each have a test of their own.

CI runs ``AUVTUI_LOG_FUZZ_CASES`` (default 48) cases in-process and ``AUVTUI_LOG_FUZZ_CLI``
(default 4) through ``python -m auvtui.logs``; a longer local run:
``AUVTUI_LOG_FUZZ_CASES=1000 AUVTUI_LOG_FUZZ_CLI=100 pytest -n 0 tests/logs/test_logs_hostile.py``,
``AUVTUI_FUZZ_REPORT=path`` writes the counts as JSON.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from logs_helpers import BAG_COLUMNS, CANON, signals, write_bag, write_csv, write_mat73

from auvtui.errors import InputError
from auvtui.logs import read_log

CASES = int(os.environ.get("AUVTUI_LOG_FUZZ_CASES") or 48)
CLI_CASES = int(os.environ.get("AUVTUI_LOG_FUZZ_CLI") or 4)
CASE_SECONDS = 120  # a case running longer is a hang (2 shared cores)
COUNTS: Counter = Counter()
FAMILIES = (
    "csv",
    "mat5",
    "mat5z",
    "mat73",
    "mat73-structure",
    "bag1",
    "bag1-bz2",
    "bag1-lz4",
    "bag2",
    "bag2-structure",
)


def _write_report() -> None:
    target = os.environ.get("AUVTUI_FUZZ_REPORT")
    if target and COUNTS:
        Path(target).write_text(json.dumps(dict(COUNTS), indent=1, sort_keys=True) + "\n")


atexit.register(_write_report)


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    """One valid log of each family, written once."""
    pytest.importorskip("rosbags")
    pytest.importorskip("h5py")
    import scipy.io

    root = tmp_path_factory.mktemp("bases")
    s = signals(n=400)
    cols = {c: s[c] for c in CANON}
    out = {"csv": write_csv(root / "a.csv", cols)}
    scipy.io.savemat(root / "a5.mat", cols)
    scipy.io.savemat(root / "a5z.mat", {"nav": cols}, do_compression=True)
    out.update(mat5=root / "a5.mat", mat5z=root / "a5z.mat")
    out["mat73"] = write_mat73(
        root / "a73.mat", {"nav": cols, "data": np.column_stack(list(cols.values())), "names": list(cols)}
    )
    out["bag1"] = write_bag(root / "a1.bag", 1, duration=6.0)
    out["bag1-bz2"] = write_bag(root / "a1z.bag", 1, duration=6.0, compression="bz2")
    out["bag1-lz4"] = write_bag(root / "a1l.bag", 1, duration=6.0, compression="lz4")
    out["bag2"] = write_bag(root / "a2", 2, duration=6.0)
    return out


MAT_COLUMNS = {c: f"nav.{c}" for c in CANON}


def _kwargs(family: str) -> dict:
    if family.startswith("bag"):
        return {"columns": BAG_COLUMNS}
    if family in ("mat5z", "mat73", "mat73-structure"):
        return {"columns": MAT_COLUMNS}
    return {}


def _mutate_bytes(rng: np.random.Generator, data: bytes, start: int = 0) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        if len(b) <= start + 1:
            break
        pos = int(rng.integers(start, len(b)))
        kind = int(rng.integers(6))
        if kind == 0:
            b[pos] ^= 1 << int(rng.integers(8))
        elif kind == 1:
            b = b[:pos]
        elif kind == 2:
            b[pos : pos + 32] = bytes(min(32, len(b) - pos))
        elif kind == 3:
            b[pos:pos] = bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8))
        elif kind == 4:
            n = int(rng.integers(1, 256))
            b[pos : pos + n] = b"\xff" * min(n, len(b) - pos)
        else:
            other = int(rng.integers(start, len(b)))
            b[pos : pos + 16] = b[other : other + 16]
    return bytes(b)


def _csv_text(rng: np.random.Generator, text: str) -> str:
    lines = text.splitlines()
    for _ in range(int(rng.integers(1, 4))):
        if not lines:
            break
        k = int(rng.integers(0, len(lines)))
        kind = int(rng.integers(10))
        fields = lines[k].split(",")
        j = int(rng.integers(0, len(fields)))
        if kind == 0:
            fields[j] = str(
                rng.choice(["1e308", "-1e308", "nan", "inf", "", "x", "1e-320", "0x1p3", "--1", '"1"'])
            )
            lines[k] = ",".join(fields)
        elif kind == 1:
            del lines[k]
        elif kind == 2:
            lines.insert(k, lines[int(rng.integers(0, len(lines)))])
        elif kind == 3:
            lines[k] = lines[k] + "," * int(rng.integers(1, 5))
        elif kind == 4:
            lines = lines[: int(rng.integers(0, 4))]
        elif kind == 5:
            lines.insert(k, "#" + "z" * int(rng.integers(1, 200000)))
        elif kind == 6:
            lines[0] = lines[0].replace(
                fields[j] if k == 0 else "u", str(rng.choice(["t", "", "u u", "\x1b[2J", "é"])), 1
            )
        elif kind == 7:
            lines = lines[:1] + lines[1:][::-1]
        elif kind == 8:
            fields[0] = repr(float(rng.uniform(-1e12, 1e12)))
            lines[k] = ",".join(fields)
        else:
            lines[k] = lines[k].replace(",", str(rng.choice([";", "\t", " ", "\x00", "\r"])))
    end = str(rng.choice(["\n", "\r\n", "\r"]))
    return end.join(lines) + end


def _mat73_structure(rng: np.random.Generator, path: Path, s: dict) -> None:
    import h5py

    write_mat73(path, {"nav": {c: s[c] for c in CANON}})
    with h5py.File(path, "r+") as f:
        kind = int(rng.integers(7))
        if kind == 0:
            f["nav"]["loop"] = f["nav"]  # a group containing itself
        elif kind == 1:
            ref = f.create_dataset("#refs#/x", data=np.zeros(3)).ref
            cell = f.create_dataset("names", data=np.array([[ref]], dtype=h5py.ref_dtype))
            cell.attrs["MATLAB_class"] = np.bytes_("cell")
            del f["#refs#/x"]  # a dangling reference
        elif kind == 2:
            f.create_dataset("huge", shape=(1, 500_000_000), dtype="f8", chunks=(1, 1 << 16))
        elif kind == 3:
            del f["nav"]["t"]
            f.create_dataset("nav/t", shape=(1, 500_000_000), dtype="f8", chunks=(1, 1 << 16))
        elif kind == 4:
            del f["nav"]["r"]
            f["nav"]["r"] = np.array([b"text"] * 400)
        elif kind == 5:
            del f["nav"]["u"]
            f["nav"].create_dataset("u", data=np.zeros((3, 4, 5)))
        else:
            g = f["nav"]
            for depth in range(60):
                g = g.create_group(f"d{depth}")


def _bag2_structure(rng: np.random.Generator, folder: Path) -> None:
    kind = int(rng.integers(5))
    meta = folder / "metadata.yaml"
    db = next(folder.glob("*.db3"))
    if kind == 0:
        meta.write_bytes(_mutate_bytes(rng, meta.read_bytes()))
    elif kind == 1:
        con = sqlite3.connect(db)
        ids = [r[0] for r in con.execute("SELECT id FROM messages")]
        for k in rng.choice(ids, size=min(5, len(ids)), replace=False):
            con.execute(
                "UPDATE messages SET data = ? WHERE id = ?",
                (bytes(rng.integers(0, 256, int(rng.integers(0, 40)), dtype=np.uint8)), int(k)),
            )
        con.commit()
        con.close()
    elif kind == 2:
        con = sqlite3.connect(db)
        con.execute("UPDATE topics SET type = 'no_pkg/msg/Nothing' WHERE name = '/depth'")
        con.commit()
        con.close()
    elif kind == 3:
        text = meta.read_text()
        meta.write_text(text.replace("version: 9", f"version: {int(rng.integers(-2, 99))}"))
    else:
        con = sqlite3.connect(db)
        con.execute(
            "UPDATE messages SET timestamp = ? WHERE id % 7 = 0", (int(rng.integers(-(2**62), 2**62)),)
        )
        con.commit()
        con.close()


def make_case(k: int, bases: dict, root: Path) -> tuple[str, Path, dict]:
    """Hostile case ``k`` (seeded from k alone): its family, the file, the read keywords."""
    rng = np.random.default_rng(np.random.SeedSequence(20260617).spawn(k + 1)[k])
    family = FAMILIES[k % len(FAMILIES)]
    base = bases[family.split("-structure")[0] if "structure" in family else family]
    target = root / f"case{k:04d}{base.suffix}"
    if family == "csv":
        target.write_text(_csv_text(rng, base.read_text()))
    elif family == "mat73-structure":
        _mat73_structure(rng, target, signals(n=400))
    elif family in ("bag2", "bag2-structure"):
        shutil.copytree(base, target)
        if family == "bag2":
            db = next(target.glob("*.db3"))
            db.write_bytes(_mutate_bytes(rng, db.read_bytes()))
        else:
            _bag2_structure(rng, target)
    else:
        start = 512 if family == "mat73" else 0
        target.write_bytes(_mutate_bytes(rng, base.read_bytes(), start))
    return family, target, _kwargs(family)


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang


def _outcome(path: Path, kwargs: dict, nps) -> str:
    """ok | refused; raises AssertionError for anything else."""
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_SECONDS)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a warning reaching the user is a failure
            read_log(path, vehicle=nps, **kwargs)
        return "ok"
    except InputError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith(str(path)), text
        return "refused"
    except _Hang:
        raise AssertionError(f"{path}: hang (over {CASE_SECONDS} s)") from None
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("k", range(CASES))
def test_hostile_log(tmp_path, bases, nps, capfd, k):
    family, path, kwargs = make_case(k, bases, tmp_path)
    try:
        result = _outcome(path, kwargs, nps)
    except AssertionError:
        COUNTS["internal error"] += 1
        raise
    except Exception:
        COUNTS["internal error"] += 1
        raise
    err = capfd.readouterr().err
    if err.strip():
        COUNTS["stray stderr"] += 1
    assert not err.strip(), f"stray stderr from {family} case {k}: {err[:300]}"
    COUNTS[result] += 1
    COUNTS[f"{family} {result}"] += 1


def _columns_arg(columns: dict) -> list[str]:
    return ["--columns", ",".join(f"{k}={v}" for k, v in columns.items())] if columns else []


@pytest.mark.parametrize("k", range(CLI_CASES))
def test_hostile_log_on_the_command_line(tmp_path, bases, k):
    """Through ``python -m auvtui.logs``: exit 0 with nothing on stderr, or exit 2 with one
    line; no traceback, no warning line."""
    family, path, kwargs = make_case(k * 7 + 3, bases, tmp_path)
    cmd = [
        sys.executable,
        "-m",
        "auvtui.logs",
        str(path),
        "--vehicle",
        "npsauv2",
        *_columns_arg(kwargs.get("columns", {})),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=CASE_SECONDS, check=False)
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    COUNTS[f"cli exit {proc.returncode}"] += 1
    assert proc.returncode in (0, 2), proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    if proc.returncode == 2:
        assert len(lines) == 1 and lines[0].startswith(f"auvtui: error: {path}"), proc.stderr
    else:
        assert lines == [], proc.stderr


# ---- each exception class the libraries raise on a corrupt file ---------------------------------


def _first_mutation(base: Path, raises, target: Path, start: int = 0, tries: int = 400) -> Path:
    """The first seeded byte mutation of ``base`` on which ``raises(path)`` is True."""
    for k in range(tries):
        rng = np.random.default_rng(k)
        target.write_bytes(_mutate_bytes(rng, base.read_bytes(), start))
        if raises(target):
            return target
    raise AssertionError(f"no mutation of {base.name} raised the class in {tries} tries")


def _library_raises(read, cls, text: str = ""):
    def check(path: Path) -> bool:
        try:
            read(path)
        except cls as err:
            return text in str(err) and type(err) is cls if cls is AssertionError else text in str(err)
        except Exception:  # noqa: BLE001 - another class: not the one looked for
            return False
        return False

    return check


def _scipy_read(path):
    import scipy.io

    scipy.io.loadmat(path, squeeze_me=True, simplify_cells=True)


def _rosbags_read(path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)


def _h5_read(path):
    import h5py

    def walk(f, group):
        for k in group:
            node = group[k]
            if isinstance(node, h5py.Group):
                walk(f, node)
            elif node.dtype == h5py.ref_dtype:
                for ref in np.asarray(node[()]).ravel():
                    f[ref][()]
            else:
                node[()]

    with h5py.File(path, "r") as f:
        walk(f, f)


def _refused(path: Path, nps, **kw) -> str:
    with pytest.raises(InputError) as info, warnings.catch_warnings():
        warnings.simplefilter("error")
        read_log(path, vehicle=nps, **kw)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


def test_zlib_error_of_a_compressed_mat_file(bases, nps, tmp_path):
    import zlib

    path = _first_mutation(bases["mat5z"], _library_raises(_scipy_read, zlib.error), tmp_path / "z.mat")
    assert "not a readable MATLAB .mat file (error:" in _refused(path, nps, columns=MAT_COLUMNS)


@pytest.mark.parametrize(
    ("cut", "cls"), [(10, "MatReadError"), (100, "IndexError"), (127, "TypeError"), (200, "OSError")]
)
def test_mat_read_errors_of_a_cut_file(bases, nps, tmp_path, cut, cls):
    """A header cut short: scipy raises MatReadError, IndexError, TypeError or OSError."""
    path = tmp_path / "t.mat"
    path.write_bytes(bases["mat5"].read_bytes()[:cut])
    with pytest.raises(Exception) as info:
        _scipy_read(path)
    assert type(info.value).__name__ == cls
    assert f"not a readable MATLAB .mat file ({cls}:" in _refused(path, nps)


@pytest.mark.parametrize(("cls", "text"), [(KeyError, ""), (RuntimeError, ""), (OSError, "")])
def test_h5py_errors_of_a_corrupt_v73_file(bases, nps, tmp_path, cls, text):
    path = _first_mutation(
        bases["mat73"], _library_raises(_h5_read, cls, text), tmp_path / "h.mat", start=512
    )
    # the reader reads only the datasets the channels need: the damage may lie elsewhere (a
    # summary) or in them (one line)
    assert _outcome(path, {"columns": MAT_COLUMNS}, nps) in ("ok", "refused")


def test_invalid_object_reference_and_a_self_referencing_group(nps, tmp_path):
    import h5py

    s = signals(n=400)
    path = write_mat73(tmp_path / "r.mat", {c: s[c] for c in CANON})
    with h5py.File(path, "r+") as f:
        ref = f.create_dataset("#refs#/gone", data=np.zeros(2)).ref
        cell = f.create_dataset("names", data=np.array([[ref]], dtype=h5py.ref_dtype))
        cell.attrs["MATLAB_class"] = np.bytes_("cell")
        del f["#refs#/gone"]
    msg = _refused(path, nps, variable="t")
    assert "variable 'names' cannot be read" in msg or "not a readable" in msg
    loop = write_mat73(tmp_path / "loop.mat", {"nav": {c: s[c] for c in CANON}})
    with h5py.File(loop, "r+") as f:
        f["nav"]["self"] = f["nav"]
    # the loop is followed once: the struct reads
    assert read_log(loop, vehicle=nps, columns=MAT_COLUMNS).record.n == 400


@pytest.mark.parametrize(
    ("family", "cls", "text"),
    [
        ("bag1-bz2", OSError, "Invalid data stream"),
        ("bag1-lz4", RuntimeError, "LZ4F_decompress"),
        ("bag1", AssertionError, ""),
        ("bag1", UnicodeDecodeError, ""),
    ],
)
def test_bag_decompression_and_parser_errors(bases, nps, tmp_path, family, cls, text):
    path = _first_mutation(bases[family], _library_raises(_rosbags_read, cls, text), tmp_path / "b.bag")
    msg = _refused(path, nps, columns=BAG_COLUMNS)
    assert "ROS bag" in msg or "cannot be read" in msg or "cannot be decoded" in msg


def test_rosbags_reader_error_of_a_broken_bag_folder(bases, nps, tmp_path):
    folder = tmp_path / "b2"
    shutil.copytree(bases["bag2"], folder)
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    assert _library_raises(_rosbags_read, Exception)(folder)
    assert "not a readable ROS bag" in _refused(folder, nps, columns=BAG_COLUMNS)
    # an empty message definition in the bag's database: its type's hash no longer matches
    folder2 = tmp_path / "b3"
    shutil.copytree(bases["bag2"], folder2)
    con = sqlite3.connect(next(folder2.glob("*.db3")))
    con.execute("UPDATE message_definitions SET encoded_message_definition = '' WHERE topic_type LIKE '%Imu'")
    con.commit()
    con.close()
    msg = _refused(folder2, nps, columns=BAG_COLUMNS)
    assert "not a readable ROS bag (AnyReaderError: Message type 'sensor_msgs/msg/Imu' hash mismatch" in msg
