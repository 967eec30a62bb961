"""``python -m auvtui.logs FILE [options]``: read a trial log as a session would, print its summary.

A quick answer to "does my log read, and what did auvtui make of it?" before writing a session:
the options are the ``log`` entry's keys. Exit 0 with the summary, 2 with the one-line error.

    python -m auvtui.logs trial-03.csv --units psi=deg,r=deg/s --scale dr=-1 --vehicle remus100
    python -m auvtui.logs trial.bag --columns r=/imu/data:angular_velocity.z,... --yaml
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
    ap.add_argument("--start-s", type=float)
    ap.add_argument("--end-s", type=float)
    ap.add_argument("--dt", type=float)
    ap.add_argument("--variable", help=".mat: the matrix variable")
    ap.add_argument("--vehicle", help="bundled name or vehicle file (decides which surfaces are required)")
    ap.add_argument("--yaml", action="store_true", help="print the summary as results.yaml has it")
    args = ap.parse_args(argv)
    from . import read_log

    try:
        vehicle = None
        if args.vehicle:
            from ..sessions.files import load_vehicle

            vehicle = load_vehicle(args.vehicle)
        data = read_log(
            args.file,
            format=args.format,
            columns=_pairs(args.columns, "--columns"),
            units=_pairs(args.units, "--units"),
            scale=_pairs(args.scale, "--scale", True),
            start_s=args.start_s,
            end_s=args.end_s,
            dt=args.dt,
            variable=args.variable,
            vehicle=vehicle,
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
