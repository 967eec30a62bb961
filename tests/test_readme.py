"""The README's commands and the documentation's links: what a newcomer reads works.

Every ``auvtui`` line of the README's ``sh`` blocks parses with the command line's own parser
and names a session that loads (a bundled example, or a file an earlier tour step writes);
the tour's steps run for real, in order, in a fresh folder (slow). The two install commands
at the top are run word for word by ``.ci/run`` on a fresh virtual environment. Every
relative link of the README and of ``docs/`` names a file that exists.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from auvtui.cli import build_parser, main
from auvtui.sessions.files import list_examples

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
#: the files the tour writes (steps 3 and 4) and the one step 6 asks the reader to make
WRITTEN = {
    "tour-results/session.yaml": "--batch --out tour-results/",
    "tour-logs/session.yaml": "--export-logs paper-experiment --out tour-logs/",
    "my-session.yaml": "a copy of tour-results/session.yaml",
}


def sh_blocks(text: str) -> list[list[str]]:
    """The command lines of each ```sh block (comments after ``#`` dropped)."""
    blocks = re.findall(r"```sh\n(.*?)```", text, flags=re.S)
    out = []
    for block in blocks:
        lines = [line.split("  #")[0].strip() for line in block.splitlines()]
        out.append([line for line in lines if line and not line.startswith("#")])
    return out


def auvtui_commands(text: str) -> list[list[str]]:
    """Every ``auvtui ...`` / ``python -m auvtui ...`` line as its arguments after the program."""
    out = []
    for block in sh_blocks(text):
        for line in block:
            words = shlex.split(line)
            if words[:1] == ["auvtui"]:
                out.append(words[1:])
            elif words[:3] == ["python", "-m", "auvtui"]:
                out.append(words[3:])
    return out


def test_the_readme_is_short_and_its_commands_are_found():
    text = README.read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 200
    commands = auvtui_commands(text)
    assert ["--list-examples"] in commands and ["--batch", "--no-plots"] in commands
    assert len(commands) >= 10


@pytest.mark.parametrize("argv", auvtui_commands(README.read_text(encoding="utf-8")), ids=" ".join)
def test_each_readme_command_parses_and_names_a_session_that_exists(argv):
    if argv == ["--help"]:
        with pytest.raises(SystemExit) as exc:
            build_parser().parse_args(argv)
        assert exc.value.code == 0
        return
    args = build_parser().parse_args(argv)
    sessions = list(args.session) + [s for s in (args.export_logs, getattr(args, "suggest", None)) if s]
    for session in sessions:  # none: the embedded default session
        assert session in list_examples() or session in WRITTEN, session


def test_the_capture_in_the_readme_is_80_by_24():
    text = README.read_text(encoding="utf-8")
    (capture,) = re.findall(r"```text\n(.*?)```", text, flags=re.S)
    lines = capture.rstrip("\n").split("\n")
    assert len(lines) == 24
    assert max(len(line) for line in lines) <= 80
    assert "auvtui" in lines[0] and "Parameters" in lines[1]


def markdown_files() -> list[Path]:
    return [README, ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("path", markdown_files(), ids=lambda p: p.name)
def test_every_relative_link_names_a_file_that_exists(path):
    text = path.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code is not a link
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    missing = []
    for link in links:
        if re.match(r"[a-z]+:", link) or link.startswith("#"):
            continue  # a URL or an anchor in the same page
        target = (path.parent / link.split("#")[0]).resolve()
        if not target.exists():
            missing.append(link)
    assert not missing, f"{path.name}: links to missing files: {missing}"


@pytest.mark.slow
def test_the_tour_runs_in_a_fresh_folder(tmp_path, monkeypatch, capsys):
    """Every headless command of the README's tour, in order, as typed, in an empty folder
    (through the command line's ``main``; the TUI lines are checked above: they parse and
    their sessions load). Step 6's session is the copy the text asks for."""
    text = README.read_text(encoding="utf-8")
    tour = text.split("## A five-minute tour", 1)[1].split("\n## ", 1)[0]
    monkeypatch.chdir(tmp_path)
    ran = 0
    for argv in auvtui_commands(tour):
        if not ({"--batch", "--list-examples", "--export-logs"} & set(argv)):
            continue
        if "my-session.yaml" in argv:
            shutil.copy(tmp_path / "tour-results" / "session.yaml", tmp_path / "my-session.yaml")
        code = main(argv)
        assert code == 0, (argv, capsys.readouterr().err[-2000:])
        ran += 1
    assert ran >= 7
    assert (tmp_path / "tour-results" / "identified-model.yaml").is_file()
    assert (tmp_path / "tour-logs" / "session.yaml").is_file()
