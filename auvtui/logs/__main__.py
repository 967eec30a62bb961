"""``python -m auvtui.logs FILE [options]``: read a trial log as a session would, print its summary.

A quick answer to "does my log read, and what did auvtui make of it?" before writing a session:
the options are the ``log`` entry's keys. Exit 0 with the summary, 2 with the one-line error.

    python -m auvtui.logs trial-03.csv --units psi=deg,r=deg/s --scale dr=-1 --vehicle remus100
    python -m auvtui.logs trial.bag --frame enu-flu --columns r=/imu/data:angular_velocity.z,... --yaml
    python -m auvtui.logs run-07/ --msg-types auv_msgs/ --columns dr=/fins:rudder,...  # a ROS 2 bag
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import InputError


def _pairs(text: str | None, option: str, number: bool = False) -> dict[str, Any] | None:
    """``a=b,c=d`` -> {a: b, c: d} (values as floats with ``number``)."""
    if not text:
        return None
    out: dict[str, Any] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InputError(f"'{item}' is not NAME=VALUE", field=option, allowed="e.g. psi=deg,r=deg/s")
        if number:
            try:
                out[key.strip()] = float(value)
            except ValueError:
                raise InputError(
                    f"'{value}' is not a number", field=f"{option} {key.strip()}", allowed="e.g. dr=-1"
                ) from None
        else:
            out[key.strip()] = value.strip()
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m auvtui.logs", description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--format", choices=("csv", "mat", "rosbag"))
    ap.add_argument("--columns", help="CHANNEL=NAME,... (bags: CHANNEL=TOPIC:FIELD.PATH)")
    ap.add_argument("--units", help="CHANNEL=UNIT,... e.g. psi=deg,r=deg/s,t=ms")
    ap.add_argument("--scale", help="CHANNEL=FACTOR,... e.g. dr=-1")
    ap.add_argument("--noise", help="CHANNEL=SIGMA,... the sensor noise in the file's units, e.g. v=0.01")
    ap.add_argument("--frame", help="ned-frd (default) or enu-flu (ROS REP 103/105)")
    ap.add_argument("--msg-types", action="append", help="bags: a .msg file or a folder of them (repeatable)")
    ap.add_argument("--scan", action="store_true", help="only the sample counts and rates (reads no data)")
    ap.add_argument("--start-s", type=float)
    ap.add_argument("--end-s", type=float)
    ap.add_argument("--dt", type=float)
    ap.add_argument("--variable", help=".mat: the matrix variable")
    ap.add_argument("--vehicle", help="bundled name or vehicle file (decides which surfaces are required)")
    ap.add_argument("--yaml", action="store_true", help="print the summary as results.yaml has it")
    args = ap.parse_args(argv)
    from . import read_log

    try:
        options = dict(
            format=args.format,
            columns=_pairs(args.columns, "--columns"),
            units=_pairs(args.units, "--units"),
            frame=args.frame,
            msg_types=args.msg_types,
            start_s=args.start_s,
            end_s=args.end_s,
            dt=args.dt,
            variable=args.variable,
            vehicle=args.vehicle or None,
        )
        if args.scan:
            from . import scan_log

            scan = scan_log(args.file, **options)
            if args.yaml:
                from ..storage import yamlfile

                print(yamlfile.dump({"scan": scan.to_dict()}, sort_keys=False), end="")
            else:
                rates = ", ".join(f"{c} {1 / d:.4g} Hz" for c, d in scan.log_dt.items() if d > 0)
                print(
                    f"{scan.file} ({scan.format}): {scan.file_samples} samples in the file ({rates}), "
                    f"{scan.duration_s:.1f} s, grid {scan.dt:g} s: {scan.grid_samples} samples per channel"
                )
            return 0
        data = read_log(
            args.file,
            scale=_pairs(args.scale, "--scale", True),
            noise=_pairs(args.noise, "--noise", True),
            **options,
        )
    except BaseException as exc:
        from ..cli import exit_code

        code = exit_code(exc)
        if code is None:
            raise
        return code
    if args.yaml:
        from ..storage import yamlfile

        print(yamlfile.dump({"log": data.summary.to_dict()}, sort_keys=False), end="")
    else:
        print("\n".join(data.summary.lines()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
