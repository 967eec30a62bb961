"""No run writes into auvtui's own installed folders, --force or not; --list-examples lists
every example even when one cannot be read."""

import shutil
from pathlib import Path

import pytest

import auvtui
import auvtui.models
from auvtui.cli import main
from auvtui.storage.outdir import package_folder_of

PACKAGE = Path(auvtui.__file__).resolve().parent
MODELS = Path(auvtui.models.__file__).resolve().parent


def _tree(root: Path) -> set[Path]:
    return set(root.rglob("*"))


@pytest.mark.parametrize(
    ("where", "args"),
    [
        (PACKAGE / "examples", ["--batch", "rich-training", "--force"]),
        (PACKAGE / "examples" / "new-sub-folder", ["--batch", "rich-training"]),
        (MODELS / "new-sub-folder", ["--batch", "rich-training", "--force"]),
        (PACKAGE / "examples", ["--export-logs", "rich-training", "--force"]),
    ],
)
def test_out_into_the_package_is_refused_before_any_work(where, args, capsys):
    roots = (PACKAGE / "examples", MODELS)
    before = {root: _tree(root) for root in roots}
    try:
        code = main([*args, "--quiet", "--out", str(where)])
        err = capsys.readouterr().err.strip()
        assert code == 2, err
        assert len(err.splitlines()) == 1 and "inside auvtui's own installed files" in err
        assert all(_tree(root) == before[root] for root in roots)
    finally:  # a broken check must not leave files in the source tree
        for root in roots:
            for path in sorted(_tree(root) - before[root], key=lambda p: -len(p.parts)):
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path, ignore_errors=True)
                elif path.exists():
                    path.unlink()


def test_a_symbolic_link_into_the_package_is_refused(tmp_path):
    link = tmp_path / "link"
    link.symlink_to(PACKAGE / "examples")
    assert package_folder_of(link) == PACKAGE
    assert package_folder_of(link / "x" / "y") == PACKAGE
    assert package_folder_of(tmp_path) is None
    assert package_folder_of(PACKAGE.parent) is None  # beside the package is not in it


def test_list_examples_lists_an_unreadable_example_and_goes_on(monkeypatch, capsys):
    monkeypatch.setattr(
        "auvtui.sessions.files.list_examples", lambda: ["paper-experiment", "results", "rich-training"]
    )
    assert main(["--list-examples"]) == 0
    out = capsys.readouterr().out.splitlines()
    # each example: its name and file, then what it does (indented) or why it cannot be read
    names = [line.split()[0] for line in out if not line.startswith(" ")]
    assert names == ["paper-experiment", "results", "rich-training"]
    said = [line for line in out if line.startswith(" ")]
    assert len(said) == 3 and "cannot be read" in said[1] and "cannot be read" not in said[0] + said[2]
