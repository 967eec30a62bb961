"""Whole-output integrity of --batch --out: temporary folder and rename, lock,
manifest-driven --force, signals, disk errors, long names, umask, child processes."""

import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from auvtui import report
from auvtui.cli import main
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import save_session
from auvtui.sessions.session import default_session
from auvtui.storage.fileio import slug
from auvtui.storage.outdir import MANIFEST, OutputFolder

# child processes: the CLI end to end
pytestmark = pytest.mark.slow


def short_session(tmp_path, name="s.yaml", **changes):
    s = default_session().replace(
        training=(Zigzag(amplitude_deg=20, duration_s=20),), validation=(), **changes
    )
    path = tmp_path / name
    save_session(s, path)
    return path


def run(path, out, *extra):
    return main(["--batch", "--quiet", "--no-plots", *extra, str(path), "--out", str(out)])


def files_under(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


def leftovers(parent, out_name):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{out_name}"))


def test_manifest_lists_every_file_with_size_and_hash(tmp_path):
    import hashlib

    out = tmp_path / "out"
    assert run(short_session(tmp_path), out) == 0
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["complete"] is True
    listed = {f["path"]: f for f in manifest["files"]}
    assert set(listed) | {MANIFEST} == set(files_under(out))
    for rel, entry in listed.items():
        data = (out / rel).read_bytes()
        assert entry["size"] == len(data)
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
    assert leftovers(tmp_path, "out") == []  # no temporary folder, no lock file


def test_force_removes_only_what_an_earlier_run_listed(tmp_path):
    out = tmp_path / "out"
    assert run(short_session(tmp_path, "a.yaml"), out) == 0
    first = [p for p in files_under(out) if p.startswith("training/")]
    assert first == ["training/01-zigzag-20-20-stbd.csv"]
    (out / "training" / "my-own.csv").write_text("mine\n")
    (out / "notes.txt").write_text("mine too\n")
    other = default_session().replace(
        training=(Zigzag(amplitude_deg=15, switch_deg=15, duration_s=20),), validation=()
    )
    path_b = tmp_path / "b.yaml"
    save_session(other, path_b)
    assert run(path_b, out, "--force") == 0
    names = files_under(out)
    assert "training/01-zigzag-20-20-stbd.csv" not in names  # the earlier run's: removed
    assert "training/01-zigzag-15-15-stbd.csv" in names
    assert (out / "training" / "my-own.csv").read_text() == "mine\n"  # the user's: kept
    assert (out / "notes.txt").read_text() == "mine too\n"
    assert json.loads((out / MANIFEST).read_text())["complete"] is True


def test_force_refuses_a_user_file_in_the_way(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.yaml").write_text("my results\n")
    assert run(short_session(tmp_path), out, "--force") == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "results.yaml" in err and "manifest" in err
    assert (out / "results.yaml").read_text() == "my results\n"


def test_force_never_follows_symlinks(tmp_path, capsys):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "01-zigzag-20-20-stbd.csv").write_text("precious\n")
    (outside / "victim.txt").write_text("precious\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "training").symlink_to(outside, target_is_directory=True)
    forged = {
        "format": "auvtui-manifest-1",
        "complete": True,
        "files": [
            {"path": "training/01-zigzag-20-20-stbd.csv"},
            {"path": "../outside/victim.txt"},
            {"path": str(outside / "victim.txt")},
        ],
    }
    (out / MANIFEST).write_text(json.dumps(forged))
    assert run(short_session(tmp_path), out, "--force") == 2
    assert "symbolic link" in capsys.readouterr().err
    assert (outside / "01-zigzag-20-20-stbd.csv").read_text() == "precious\n"
    assert (outside / "victim.txt").read_text() == "precious\n"
    # without the symlinked folder in the way the run goes through, and still removes nothing outside
    (out / "training").unlink()
    assert run(short_session(tmp_path), out, "--force") == 0
    assert (outside / "victim.txt").read_text() == "precious\n"


def test_a_second_run_on_the_same_out_is_refused(tmp_path, capsys):
    out = tmp_path / "out"
    holder = OutputFolder(out)
    holder.prepare()
    try:
        assert run(short_session(tmp_path), out) == 2
        err = capsys.readouterr().err
        assert "another auvtui run" in err and str(os.getpid()) in err
        assert not out.exists()
    finally:
        holder.release()
    assert run(short_session(tmp_path), out) == 0


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_signal_while_writing_leaves_nothing_that_looks_complete(tmp_path, monkeypatch, capsys, signame):
    sig = getattr(signal, signame)
    real = report.write_csv
    calls = []

    def write_then_signal(path, result):
        real(path, result)
        calls.append(path)
        os.kill(os.getpid(), sig)
        time.sleep(0.5)  # the handler runs here

    monkeypatch.setattr(report, "write_csv", write_then_signal)
    if sig == signal.SIGINT:
        # a job started in the background by a non-interactive shell inherits SIGINT ignored
        # (POSIX), and Python then installs no KeyboardInterrupt handler: give it the usual one
        old = signal.signal(signal.SIGINT, signal.default_int_handler)
    out = tmp_path / "out"
    try:
        code = run(short_session(tmp_path), out)
    finally:
        if sig == signal.SIGINT:
            signal.signal(signal.SIGINT, old)
    assert code == (130 if sig == signal.SIGINT else 128 + sig)
    assert calls  # the signal came during the writing
    assert not out.exists()
    assert leftovers(tmp_path, "out") == []
    assert "Traceback" not in capsys.readouterr().err


def test_signal_during_a_forced_rewrite_keeps_the_old_complete_set(tmp_path, monkeypatch):
    out = tmp_path / "out"
    path = short_session(tmp_path)
    assert run(path, out) == 0
    before = {p: (out / p).read_bytes() for p in files_under(out)}
    real = report.write_csv

    def write_then_term(p, result):
        real(p, result)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.5)

    monkeypatch.setattr(report, "write_csv", write_then_term)
    assert run(path, out, "--force") == 128 + signal.SIGTERM
    assert {p: (out / p).read_bytes() for p in files_under(out)} == before


def test_file_size_limit_names_the_file_and_writes_nothing(tmp_path):
    path = short_session(tmp_path)
    out = tmp_path / "out"
    code = textwrap.dedent(f"""
        import resource, sys
        from auvtui.cli import main
        resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))
        sys.exit(main(["--batch", "--quiet", "--no-plots", {str(path)!r}, "--out", {str(out)!r}]))
    """)
    env = dict(os.environ, AUVTUI_JIT_CACHE="0", NUMBA_CACHE_DIR=str(tmp_path / "nc"))
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env, check=False
    )
    assert proc.returncode == 1, proc.stderr
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "training/01-zigzag-20-20-stbd.csv" in err and "too large" in err.lower()
    assert not out.exists() and leftovers(tmp_path, "out") == []


def test_disk_full_names_the_file(tmp_path, monkeypatch, capsys):
    import errno

    from auvtui.storage import fileio

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    path = short_session(tmp_path)
    monkeypatch.setattr(fileio.os, "fsync", full)
    out = tmp_path / "out"
    assert run(path, out) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "No space left on device" in err and str(out) in err and ".yaml" in err
    assert not out.exists() and leftovers(tmp_path, "out") == []


def test_long_maneuver_names_are_shortened_before_the_run(tmp_path):
    long_name = "a very long maneuver name " * 10  # 260 characters
    s = default_session().replace(
        training=(Zigzag(amplitude_deg=20, duration_s=20, name=long_name),), validation=()
    )
    path = tmp_path / "long.yaml"
    save_session(s, path)
    out = tmp_path / "out"
    assert run(path, out) == 0
    (csv,) = [p for p in files_under(out) if p.startswith("training/")]
    assert len(Path(csv).name) <= 80
    # two long names that differ only at the end keep distinct files
    assert slug(long_name + "x") != slug(long_name + "y")


def test_out_path_too_long_is_refused_before_the_run(tmp_path, capsys):
    deep = tmp_path
    for _ in range(16):
        deep = deep / ("g" * 250)
    out = deep / "out"
    started = time.perf_counter()
    assert run(short_session(tmp_path), out) == 2
    assert time.perf_counter() - started < 5
    assert "--out" in capsys.readouterr().err
    assert not (tmp_path / ("g" * 250)).exists()  # nothing was created


def test_new_files_honour_the_umask(tmp_path):
    old = os.umask(0o002)
    try:
        out = tmp_path / "out"
        assert run(short_session(tmp_path), out) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o775
    assert stat.S_IMODE((out / "training").stat().st_mode) == 0o775
    for rel in ("results.yaml", "session.yaml", MANIFEST, "training/01-zigzag-20-20-stbd.csv"):
        assert stat.S_IMODE((out / rel).stat().st_mode) == 0o664, rel


def _children(pid):
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _alive(pid):
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_libsvm_worker_dies_with_the_parent(tmp_path, how):
    s = default_session().replace(
        training=(Zigzag(amplitude_deg=20, duration_s=600),),
        validation=(),
        identification=default_session().identification.replace(solver="svr", C=1000.0, epsilon=1e-7),
    )
    path = tmp_path / "slow.yaml"
    save_session(s, path)
    proc = subprocess.Popen(
        [sys.executable, "-m", "auvtui", "--batch", "--quiet", str(path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    kids: list[int] = []
    try:
        deadline = time.time() + 120
        while time.time() < deadline and not kids and proc.poll() is None:
            time.sleep(0.2)
            kids = _children(proc.pid)
        assert kids, "no libsvm worker was started"
        time.sleep(0.5)
        os.kill(proc.pid, getattr(signal, how))
        code = proc.wait(timeout=30)
        if how == "SIGTERM":
            assert code == 128 + signal.SIGTERM
            assert "Traceback" not in proc.stderr.read()
        gone = time.time() + 5
        while time.time() < gone and any(_alive(k) for k in kids):
            time.sleep(0.1)
        assert not any(_alive(k) for k in kids)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=30)
        for k in kids:  # a failed check must not leave a worker running
            if _alive(k):
                os.kill(k, signal.SIGKILL)
