"""--export-logs under SIGINT, SIGTERM and SIGHUP: like --batch, it stops with 128 + n, one
line on stderr, and leaves nothing half-written (the folder absent, no temporary beside it)."""

import os
import signal
import time

import pytest

from auvtui.cli import main
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions import logexport
from auvtui.sessions.files import save_session
from auvtui.sessions.session import default_session


@pytest.mark.parametrize("signame", ["SIGTERM", "SIGHUP", "SIGINT"])
def test_signal_while_exporting_leaves_nothing(tmp_path, monkeypatch, capsys, signame):
    sig = getattr(signal, signame)
    session = default_session().replace(
        training=(Zigzag(duration_s=20), Zigzag(amplitude_deg=10, duration_s=20)), validation=()
    )
    path = save_session(session, tmp_path / "s.yaml").source
    real = logexport.atomic_write_text
    calls = []

    def write_then_signal(target, text):
        real(target, text)
        calls.append(target)
        os.kill(os.getpid(), sig)
        time.sleep(0.5)  # the handler runs here

    monkeypatch.setattr(logexport, "atomic_write_text", write_then_signal)
    old = signal.signal(signal.SIGINT, signal.default_int_handler) if sig == signal.SIGINT else None
    out = tmp_path / "logs"
    before = signal.getsignal(signal.SIGTERM)
    try:
        code = main(["--export-logs", str(path), "--out", str(out), "--quiet"])
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)
    err = capsys.readouterr().err
    assert code == (130 if sig == signal.SIGINT else 128 + sig), err
    assert calls  # the signal came during the writing
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert signal.getsignal(signal.SIGTERM) is before  # the handlers are put back
