"""Measured trial logs (CSV, MATLAB .mat v5/v7.3, ROS 1/2 bags) as uniform-grid Records.

    from auvtui.logs import read_log
    data = read_log("trial-03.csv", units={"psi": "deg"}, start_s=10, vehicle=vehicle)
    for record in data.records: ...        # one auvtui.data.record.Record per gap-free segment
    data.summary.to_dict()                 # duration, rate, gaps, ranges, surge, units read

No Textual here; the readers for .mat v7.3 (h5py) and bags (rosbags) are imported only when
such a file is read.
"""

from .channels import CANONICAL, OPTIONAL, REQUIRED, UNITS
from .condition import Gap, LogData, LogSummary, required_channels
from .reader import FORMATS, detect_format, read_log

__all__ = [
    "CANONICAL",
    "FORMATS",
    "OPTIONAL",
    "REQUIRED",
    "UNITS",
    "Gap",
    "LogData",
    "LogSummary",
    "detect_format",
    "read_log",
    "required_channels",
]
