"""A log's size from its index alone (``scan_log`` / ``LogEntry.scan``), and a v7.3 file read
only as far as its mapped datasets."""

from __future__ import annotations

import pytest
import scipy.io
from logs_helpers import (
    BAG_COLUMNS,
    CANON,
    ROS_COLUMNS,
    kinematic_signals,
    signals,
    write_bag,
    write_csv,
    write_mat73,
)

from auvtui.errors import InputError
from auvtui.logs import read_log, scan_log


def _agrees(path, **kw):
    scan = scan_log(path, **kw)
    data = read_log(path, **kw)
    # a bag's index has its record times (a few ms after the stamps): the rates to 0.1 %
    exact = not str(path).endswith(("b", ".bag"))
    assert abs(scan.grid_samples - sum(r.n for r in data.records)) <= (0 if exact else 1)
    assert scan.dt == pytest.approx(data.summary.dt, rel=1e-6 if exact else 1e-3)
    return scan, data


def test_csv_scan_counts_rows_and_rates_without_parsing(tmp_path, nps):
    s = signals(n=1501, dt=0.02)
    path = write_csv(tmp_path / "a.csv", {c: s[c] for c in CANON}, header_comment="trial")
    scan, data = _agrees(path, vehicle=nps)
    assert scan.samples["u"] == 1501 and scan.file_samples == 1501 * (len(CANON) - 1)
    assert scan.log_dt["r"] == pytest.approx(0.02) and scan.duration_s == pytest.approx(30.0)
    # a window and a dt
    scan = scan_log(path, vehicle=nps, start_s=5, end_s=25, dt=0.05)
    assert scan.duration_s == pytest.approx(20.0) and scan.grid_samples == 401
    # CR-only line ends
    cr = tmp_path / "cr.csv"
    cr.write_bytes(path.read_bytes().replace(b"\n", b"\r"))
    assert scan_log(cr, vehicle=nps).samples["u"] == 1501


@pytest.mark.parametrize("version", ["v5", "v7.3"])
def test_mat_scan_reads_the_time_vector_only(tmp_path, nps, version):
    s = signals(n=801)
    path = tmp_path / "a.mat"
    if version == "v5":
        scipy.io.savemat(path, {c: s[c] for c in CANON})
    else:
        write_mat73(path, {c: s[c] for c in CANON})
    scan, _ = _agrees(path, vehicle=nps)
    assert scan.samples["psi"] == 801 and scan.format == "mat"


def test_bag_scan_from_the_index(tmp_path):
    pytest.importorskip("rosbags")
    from logs_helpers import write_ros_bag

    bag = write_ros_bag(tmp_path / "b", kinematic_signals(n=1001))
    scan, data = _agrees(bag, columns=ROS_COLUMNS, frame="enu-flu", vehicle="remus100")
    assert scan.samples["r"] == 1001 and scan.samples["v"] == 201 and scan.samples["dr"] == 501
    assert scan.log_dt["v"] == pytest.approx(0.1, rel=0.01)
    assert scan.dt == pytest.approx(0.02, rel=0.01)  # the IMU sets the grid
    one = write_bag(tmp_path / "one.bag", 1, duration=8.0)
    assert scan_log(one, columns=BAG_COLUMNS).samples["z"] == 41


def test_log_entry_scan_and_its_errors(tmp_path, nps):
    from auvtui.sessions.logentry import LogEntry

    s = signals(n=601)
    write_csv(tmp_path / "e.csv", {c: s[c] for c in CANON})
    entry = LogEntry(file="e.csv", dt=0.04).resolved_in(tmp_path)
    scan = entry.scan(tmp_path, nps)
    assert scan.grid_samples == 301 and scan.to_dict()["dt_s"] == 0.04
    with pytest.raises(InputError, match="not found"):
        LogEntry(file="missing.csv").scan(tmp_path)


def test_v73_reads_only_the_datasets_the_entry_maps(tmp_path, nps, monkeypatch):
    """A small file declaring a 5e8-double dataset it never uses (4 GB if read)."""
    import h5py

    from auvtui.logs import matlog

    s = signals(n=600)
    path = write_mat73(tmp_path / "big.mat", {c: s[c] for c in CANON} | {"notes": "a long trial"})
    with h5py.File(path, "r+") as f:
        f.create_dataset("unused", shape=(1, 500_000_000), dtype="f8", chunks=(1, 1 << 16))
    assert path.stat().st_size < 200_000
    read: list[str] = []
    real = matlog.h5_value

    def spy(f, node, depth=0):
        read.append(node.name)
        return real(f, node, depth)

    monkeypatch.setattr(matlog, "h5_value", spy)
    assert read_log(path, vehicle=nps).record.n == 600
    assert "/unused" not in read and "/notes" not in read and set(read) == {f"/{c}" for c in CANON}
    # mapped, it is refused before a byte of it is read
    with pytest.raises(
        InputError, match=r"variable 'unused' declares 500000000 values \(4 GB\) in a file of"
    ):
        read_log(path, vehicle=nps, columns={"x": "unused"})
