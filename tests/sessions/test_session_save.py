"""Saving a session (TUI save): through a symbolic link to its target, comments kept,
the folder fsynced after the rename."""

import os

import yaml

from auvtui.sessions.files import load_session, save_session
from auvtui.storage import fileio

COMMENTED = """\
# my experiment: keep this header
version: 1
name: mine            # the name I chose
dt: 0.02              # 50 Hz
seed: 3
training:
  # the one zigzag
  - {type: zigzag, amplitude_deg: 20, duration_s: 30}
validation: []
identification:
  epsilon: 1e-6       # thin tube
  C: null             # the solver's default
"""


def test_save_through_a_symlink_writes_the_target(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    target = real / "s.yaml"
    target.write_text(COMMENTED)
    link = tmp_path / "link.yaml"
    link.symlink_to(target)
    s = load_session(link)
    save_session(s.replace(seed=7), link)
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert load_session(target).seed == 7


def test_save_keeps_the_comments(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(COMMENTED)
    s = load_session(path)
    save_session(s.replace(seed=11, dt=0.01), path)
    text = path.read_text()
    for comment in (
        "# my experiment: keep this header",
        "# the name I chose",
        "# the one zigzag",
        "# thin tube",
    ):
        assert comment in text, text
    again = load_session(path)
    assert again.seed == 11 and again.dt == 0.01 and again == s.replace(seed=11, dt=0.01)
    assert "1e-6" in text  # an unchanged value keeps its spelling
    assert "  C: null             # the solver's default" in text  # not rewritten as "C:"


def test_save_without_comments_is_the_plain_form(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("version: 1\nseed: 2\n")
    save_session(load_session(path).replace(seed=5), path)
    assert yaml.safe_load(path.read_text())["seed"] == 5


def test_save_fsyncs_the_folder_after_the_rename(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync

    def spy(fd):
        synced.append(os.path.isdir(f"/proc/self/fd/{fd}") or os.stat(fd).st_mode)
        return real_fsync(fd)

    monkeypatch.setattr(fileio.os, "fsync", spy)
    path = tmp_path / "s.yaml"
    path.write_text("version: 1\n")
    save_session(load_session(path), path)
    assert True in synced  # a folder descriptor was fsynced
