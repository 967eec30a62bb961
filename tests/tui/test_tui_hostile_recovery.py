"""Hostile recovery files: the TUI starts on each (with a notice naming the file it set
aside, or an offer when the file still reads as a session), never crashes, never freezes.

The cases: invalid UTF-8, deep nesting, an alias bomb, a huge file, wrong types, binary
junk, an empty file, a folder in its place, then random mutations of a good recovery
file (bytes flipped, cut, aliases and brackets inserted) from a fixed seed.
``AUVTUI_FUZZ_RECOVERY`` sets the number of mutations (CI: 8), e.g.
``AUVTUI_FUZZ_RECOVERY=200 python -m pytest tests/tui/test_tui_hostile_recovery.py -n 0``."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import time

import pytest

pytest.importorskip("textual")

from tui_helpers import SIZE, settle

from auvtui.sessions.session import default_session
from auvtui.storage import yamlfile
from auvtui.tui.app import AuvApp
from auvtui.tui.dialogs import ConfirmDialog
from auvtui.tui.state.recovery import recovery_path
from auvtui.tui.state.workspace import Workspace

MUTATIONS = int(os.environ.get("AUVTUI_FUZZ_RECOVERY", "8"))
SEED = int(os.environ.get("AUVTUI_FUZZ_SEED", "20261219"))


def good_recovery() -> bytes:
    session = default_session()
    session = session.replace(coefficient_overrides={"N_r": -0.02})
    data = {"recovery_of": None, "written": "2026-12-19T10:00:00Z", "session": session.to_dict()}
    return ("# auvtui recovery file\n" + yamlfile.dump(data)).encode()


def alias_bomb(levels: int = 12) -> bytes:
    lines = ["l0: &l0 [x, x, x, x, x, x, x, x, x]"]
    for k in range(1, levels):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    lines.append(f"session: *l{levels - 1}")
    return ("\n".join(lines) + "\n").encode()


FIXED: dict[str, bytes | None] = {
    "not-utf8": b"recovery_of: null\nsession: {name: \xff\xfe\x80}\n",
    "deep-lists": b"session: " + b"[" * 100_000 + b"]" * 100_000 + b"\n",
    "deep-maps": b"session:\n" + b"".join(b" " * k + b"a:\n" for k in range(1, 2000)),
    "alias-bomb": alias_bomb(),
    "huge": None,  # 300 MB, sparse: refused by its size before it is read
    "session-a-number": b"recovery_of: null\nsession: 5\n",
    "wrong-types": b"recovery_of: [1]\nsession: {training: 3}\n",
    "bad-maneuver": b"recovery_of: null\nsession: {training: [{type: zigzag, amplitude_deg: 1e400}]}\n",
    "binary": bytes(range(256)) * 16,
    "empty": b"",
    "tags": b"!!python/object/apply:os.system ['echo pwned']\n",
}


def mutations(n: int, rng: random.Random) -> dict[str, bytes]:
    base = good_recovery()
    out = {}
    for k in range(n):
        data = bytearray(base)
        how = rng.choice(("flip", "cut", "alias", "brackets", "splice"))
        if how == "flip":
            for _ in range(rng.randint(1, 20)):
                data[rng.randrange(len(data))] = rng.randrange(256)
        elif how == "cut":
            data = data[: rng.randrange(len(data))]
        elif how == "alias":
            at = rng.randrange(len(data))
            data[at:at] = b" &a [*a, *a] "
        elif how == "brackets":
            at = rng.randrange(len(data))
            data[at:at] = b"{[" * rng.randint(50, 5000)
        else:
            a, b = sorted(rng.randrange(len(data)) for _ in range(2))
            data[a:a] = data[a:b] * rng.randint(2, 50)
        out[f"mutation-{k}-{how}"] = bytes(data)
    return out


def cases() -> dict[str, bytes | None]:
    return {**FIXED, **mutations(MUTATIONS, random.Random(SEED))}


def dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def plant(content: bytes | None):
    """A recovery file of the new session, left by a process that has died."""
    bad = recovery_path(None, pid=dead_pid())
    bad.parent.mkdir(parents=True, exist_ok=True)
    if content is None:
        with open(bad, "wb") as out:
            out.truncate(300 * 1024 * 1024)
    else:
        bad.write_bytes(content)
    return bad


@pytest.mark.parametrize("name", list(cases()))
def test_every_hostile_recovery_file_is_offered_or_set_aside_at_once(state_dir, name):
    """The workspace's check (what the TUI runs at start) on every case: a notice and the
    file renamed, or an offer of a session that passed the session checks; in well under
    a second, never an exception."""
    bad = plant(cases()[name])
    ws = Workspace(default_session())
    start = time.monotonic()
    found = ws.left_behind()
    assert time.monotonic() - start < 10.0, name  # a freeze was minutes; a loaded machine: seconds
    if found.recovery is None:
        assert len(found.notices) == 1 and "set aside as" in found.notices[0], (name, found.notices)
        assert not bad.exists()
    else:
        assert found.session is not None and found.notices == []


@pytest.mark.parametrize(
    "name", ["not-utf8", "deep-lists", "alias-bomb", "huge", "wrong-types", *list(cases())[len(FIXED) :][:2]]
)
async def test_the_tui_starts_on_a_hostile_recovery_file(state_dir, name):
    bad = plant(cases()[name])
    app = AuvApp(default_session())
    start = time.monotonic()
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        assert time.monotonic() - start < 20.0
        notices = [n.message for n in app._notifications]
        offered = isinstance(app.screen, ConfirmDialog) and "Restore them?" in app.screen.question
        set_aside = any("could not be read" in m and "set aside as" in m for m in notices)
        assert offered or set_aside, (name, notices)
        if set_aside:
            assert not bad.exists() and any(".unreadable-" in p.name for p in bad.parent.iterdir())
        await pilot.press("escape")  # the offer, if any: not now
        await settle(app, pilot)
        await pilot.press("2")
        await settle(app, pilot)
        assert app.query_one("#tabs").active == "maneuvers"
    assert app._exception is None and app.crash is None
