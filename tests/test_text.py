"""Untrusted text printed by the CLI and written to report.txt: control characters are
shown as escapes, never obeyed by the terminal."""

from __future__ import annotations

import pytest
from hostile_helpers import hostile_session

from auvtui.cli import main
from auvtui.errors import InputError
from auvtui.text import printable, printable_line


@pytest.mark.parametrize(
    ("raw", "shown"),
    [
        ("plain [b]markup[/b]", "plain [b]markup[/b]"),
        ("title \x1b]2;pwned\x07 end", "title \\x1b]2;pwned\\x07 end"),
        ("red \x1b[31m", "red \\x1b[31m"),
        ("a\rb\x08c\x7fd\x9be", "a\\x0db\\x08c\\x7fd\\x9be"),
        ("tab\tnul\x00", "tab\\x09nul\\x00"),
        ("bidi \u202eevil\u2066", "bidi \\u202eevil\\u2066"),
        ("line\u2028sep", "line\\u2028sep"),
        ("two\nlines", "two\nlines"),
        ("é ü 日本 ✓", "é ü 日本 ✓"),
    ],
)
def test_printable_escapes_control_characters_only(raw, shown):
    assert printable(raw) == shown
    assert printable(printable(raw)) == shown  # once escaped, nothing more to escape
    assert "\n" not in printable_line(raw)


def test_an_input_error_is_one_printable_line():
    error = InputError("bad \x1b[2J value\nhere", source="f\x1b]2;x\x07.csv", field="columns")
    text = str(error)
    assert "\x1b" not in text and "\x07" not in text and "\n" not in text
    assert "f\\x1b]2;x\\x07.csv" in text


def test_batch_prints_no_escape_sequence_of_a_hostile_session(tmp_path, capsys):
    """The session's name, labels and log columns hold escape sequences and markup: the
    report on stdout, report.txt and stderr show them escaped."""
    path = hostile_session(tmp_path)
    code = main(["--batch", str(path), "--no-plots", "--out", str(tmp_path / "out")])
    out, err = capsys.readouterr()
    assert code == 0, err
    report = (tmp_path / "out" / "report.txt").read_text()
    for text in (out, err, report):
        assert "\x1b" not in text and "\x07" not in text
    assert "[draft] \\x1b]2;pwned\\x07 [/]" in report
    assert "zz [/] \\x1b[31m red [b]bold" in report
