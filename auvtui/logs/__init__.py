"""Measured trial logs (CSV, MATLAB .mat v5/v7.3, ROS 1/2 bags) as uniform-grid Records.

    from auvtui.logs import read_log
    data = read_log("trial-03.csv", units={"psi": "deg"}, start_s=10, vehicle="remus100")
    for record in data.records: ...        # one auvtui.data.record.Record per gap-free segment
    data.summary.to_dict()                 # duration, rate, gaps, ranges, surge, noise, units read
    scan_log("trial-03.csv").grid_samples  # sample counts without reading the data

No Textual here; the readers for .mat v7.3 (h5py) and bags (rosbags) are imported only when
such a file is read.
"""

from .channels import CANONICAL, OPTIONAL, REQUIRED, UNITS
from .condition import required_channels
from .frames import FRAMES
from .reader import FORMATS, detect_format, read_log
from .scan import LogScan, scan_log
from .summary import Gap, LogData, LogSummary

__all__ = [
    "CANONICAL",
    "FORMATS",
    "FRAMES",
    "OPTIONAL",
    "REQUIRED",
    "UNITS",
    "Gap",
    "LogData",
    "LogScan",
    "LogSummary",
    "detect_format",
    "read_log",
    "required_channels",
    "scan_log",
]
