"""Hostile or odd files: the one YAML reader refuses them at once, in one line, exit 2."""

import os
import resource
import time

import pytest

from auvtui.cli import main
from auvtui.errors import InputError
from auvtui.storage.yamlfile import MAX_DEPTH, MAX_FILE_BYTES, read_yaml


def alias_bomb(depth: int) -> str:
    """Under 500 bytes at depth 9: 9^10 leaves when expanded."""
    names = "abcdefghijklmnop"
    lines = ["a: &a [x,x,x,x,x,x,x,x,x]"]
    for k in range(1, depth + 1):
        lines.append(f"{names[k]}: &{names[k]} [" + ",".join([f"*{names[k - 1]}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def batch_exit(tmp_path, capsys, text, name="s.yaml"):
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    code = main(["--batch", "--quiet", "--no-plots", str(path)])
    err = capsys.readouterr().err.strip()
    return code, err, path


def assert_one_line_exit_2(code, err, path):
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err and "internal error" not in err
    assert str(path) in err
    assert len(err) < 800


def test_alias_bomb_is_refused_fast_and_small(tmp_path, capsys):
    text = "version: 1\n" + alias_bomb(9)
    assert len(text.encode()) < 500
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    started = time.perf_counter()
    code, err, path = batch_exit(tmp_path, capsys, text)
    assert time.perf_counter() - started < 2.0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100_000  # kB
    assert_one_line_exit_2(code, err, path)
    assert "aliases expanded" in err


def test_moderate_aliases_map_each_node_once(tmp_path):
    # depth 5: 9^6 = 531441 leaves when expanded, but only ~60 distinct nodes
    path = tmp_path / "a.yaml"
    path.write_text("k: 1\n" + alias_bomb(4))
    started = time.perf_counter()
    data, lines = read_yaml(path, "session")
    assert time.perf_counter() - started < 1.0
    assert len(lines) < 200 and data["k"] == 1


@pytest.mark.parametrize("style", ["flow", "block"])
def test_deep_nesting_is_one_line(tmp_path, capsys, style):
    if style == "flow":
        text = "version: 1\nname: " + "[" * 500 + "]" * 500 + "\n"
    else:
        text = "version: 1\n" + "".join("  " * k + f"k{k}:\n" for k in range(500))
    code, err, path = batch_exit(tmp_path, capsys, text)
    assert_one_line_exit_2(code, err, path)
    assert f"more than {MAX_DEPTH} levels" in err


def test_nesting_within_the_limit_is_read(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text("x: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2) + "\n")
    data, _ = read_yaml(path, "session")
    assert "x" in data


def test_recursive_alias_is_refused(tmp_path, capsys):
    code, err, path = batch_exit(tmp_path, capsys, "version: 1\nnoise: &a {v: *a}\n")
    assert_one_line_exit_2(code, err, path)


def test_fifo_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    started = time.perf_counter()
    assert main(["--batch", "--quiet", str(fifo)]) == 2
    assert time.perf_counter() - started < 5.0
    err = capsys.readouterr().err.strip()
    assert_one_line_exit_2(2, err, fifo)
    assert "FIFO" in err


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_device_is_refused(capsys):
    assert main(["--batch", "--quiet", "/dev/zero"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "device" in err


def test_vehicle_file_that_is_a_device_is_refused(tmp_path, capsys):
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null")
    link = tmp_path / "v.yaml"
    link.symlink_to("/dev/null")
    code, err, _ = batch_exit(tmp_path, capsys, "version: 1\nvehicle: ./v.yaml\n")
    assert code == 2 and len(err.splitlines()) == 1 and "device" in err


def test_file_size_limit(tmp_path, capsys):
    big = "version: 1\n" + "#" * (MAX_FILE_BYTES + 10) + "\n"
    code, err, path = batch_exit(tmp_path, capsys, big)
    assert_one_line_exit_2(code, err, path)
    assert "too large" in err


@pytest.mark.parametrize(
    "text, word",
    [
        ("version: 1\nseed: " + "9" * 5000 + "\n", "cannot be read"),  # ValueError (int digits)
        ("version: 1\nseed: 1e400\n", "seed"),  # inf float
        ("version: 1\nname: !!timestamp 2001-13-45\n", ""),  # ValueError in a constructor
        ("version: 1\nname: !!binary ^^^^\n", ""),
    ],
)
def test_values_that_break_the_constructor_are_one_line(tmp_path, capsys, text, word):
    code, err, path = batch_exit(tmp_path, capsys, text)
    assert_one_line_exit_2(code, err, path)
    assert word in err


def test_merge_key_cannot_override_a_key(tmp_path, capsys):
    text = "version: 1\nbase: &b {dt: 0.02}\n"  # 'base' is unknown anyway: check the reader itself
    path = tmp_path / "m.yaml"
    path.write_text("a: &a {dt: 0.02}\nm:\n  <<: *a\n  dt: 0.01\n")
    with pytest.raises(InputError) as info:
        read_yaml(path, "session")
    assert "duplicate key 'dt'" in str(info.value) and "merge" in str(info.value)
    path.write_text("a: &a {dt: 0.02}\nb: &b {dt: 0.01}\nm:\n  <<: [*a, *b]\n")
    with pytest.raises(InputError) as info:
        read_yaml(path, "session")
    assert "two merges" in str(info.value)
    path.write_text("a: &a {dt: 0.02}\nm:\n  <<: *a\n  <<: *a\n")
    with pytest.raises(InputError):
        read_yaml(path, "session")
    path.write_text("a: &a {dt: 0.02}\nm:\n  <<: *a\n  seed: 1\n")
    data, _ = read_yaml(path, "session")
    assert data["m"] == {"dt": 0.02, "seed": 1}
    del text


def test_merge_key_duplicate_in_a_session_exits_2(tmp_path, capsys):
    text = (
        "version: 1\ntraining:\n  - &z {type: zigzag, amplitude_deg: 20, duration_s: 20}\n"
        "validation:\n  - <<: *z\n    amplitude_deg: 10\n"
    )
    code, err, path = batch_exit(tmp_path, capsys, text)
    assert_one_line_exit_2(code, err, path)
    assert "amplitude_deg" in err and ":6:" in err


@pytest.mark.parametrize(
    "text",
    [
        "version: 1\nname: 5\nvehicle: " + "x" * 1_000_000 + "\n",
        "version: 1\n" + "k" * 1000 + ": 1\n",
        "version: 1\ntraining:\n  - {type: " + "z" * 100_000 + "}\n",
        "version: 1\nspeed_kn: '" + "9" * 100_000 + "'\n",
    ],
)
def test_echoed_values_are_cut(tmp_path, capsys, text):
    code, err, path = batch_exit(tmp_path, capsys, text)
    assert_one_line_exit_2(code, err, path)
    assert len(err) - len(str(path)) < 700


def test_tilde_of_an_unknown_user_is_an_input_error(tmp_path, capsys):
    code, err, path = batch_exit(tmp_path, capsys, "version: 1\nvehicle: ~no-such-user-x/v.yaml\n")
    assert_one_line_exit_2(code, err, path)
    assert "no such user" in err
    assert main(["--batch", "--quiet", "~no-such-user-x/s.yaml"]) == 2
    assert "no such user" in capsys.readouterr().err
