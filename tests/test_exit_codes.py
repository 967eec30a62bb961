"""One ladder from an exception to the exit code and its line on stderr (``cli.exit_code``),
shared by ``--batch``, ``--export-logs`` and ``python -m auvtui.logs``."""

import errno
import signal
import threading

import pytest

from auvtui.cli import Terminated, exit_code
from auvtui.errors import Cancelled, InputError, SimulationError


@pytest.mark.parametrize(
    ("exc", "code", "line"),
    [
        (InputError("bad", field="dt", allowed="0 < dt"), 2, "auvtui: error: dt: bad (allowed: 0 < dt)"),
        (SimulationError("diverged at t = 3 s"), 1, "auvtui: error: diverged at t = 3 s"),
        (Cancelled("fit cancelled"), 1, "auvtui: error: fit cancelled"),
        (OSError(errno.ENOSPC, "No space left on device", "out/a.csv"), 1, "out/a.csv: No space left"),
        (OSError(errno.EIO, "Input/output error"), 1, "auvtui: error: Input/output error"),
        (ZeroDivisionError("float division"), 1, "internal error: ZeroDivisionError: float division"),
        (KeyboardInterrupt(), 130, "auvtui: interrupted"),
        (Terminated(signal.SIGTERM), 143, "stopped by SIGTERM"),
        (Terminated(signal.SIGHUP), 129, "stopped by SIGHUP"),
    ],
)
def test_each_ending_has_its_code_and_one_line(exc, code, line, capsys, monkeypatch):
    monkeypatch.delenv("AUVTUI_DEBUG", raising=False)
    assert exit_code(exc) == code
    err = capsys.readouterr().err.strip()
    assert line in err and len(err.splitlines()) == 1


def test_an_interruption_sets_the_cancel_event(capsys):
    for exc in (KeyboardInterrupt(), Terminated(signal.SIGTERM)):
        cancel = threading.Event()
        exit_code(exc, cancel)
        assert cancel.is_set()
    cancel = threading.Event()
    exit_code(InputError("bad"), cancel)
    assert not cancel.is_set()


def test_what_is_not_an_error_propagates(monkeypatch):
    assert exit_code(SystemExit(3)) is None
    monkeypatch.setenv("AUVTUI_DEBUG", "1")
    assert exit_code(ZeroDivisionError()) is None  # the traceback, on request
    assert exit_code(InputError("bad")) == 2  # input errors stay one line
