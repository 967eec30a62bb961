"""Fuzz test: hypothesis mutates the bundled example sessions and vehicle files (types,
NaN/inf/huge values, unknown and duplicate keys, aliases, nesting, garbage) and runs
``--batch --out`` on each. Every case must end with exit 0, 1 or 2; exit 2 with exactly one
line on stderr; never a traceback or an "internal error"; nothing non-finite written; each
case within a time bound.

CI runs 25 + 25 cases (under 60 s); ``HYPOTHESIS_PROFILE=long`` runs 500 + 500 = 1,000
(``AUVTUI_FUZZ_CASES=N`` any other number). ``AUVTUI_FUZZ_REPORT=path`` writes the counts
(exit codes, internal errors, hangs, tracebacks, seconds) as JSON.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import json
import math
import os
import signal
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvtui.cli import main
from auvtui.sessions.files import example_path, list_examples, models_dir

CASES = int(
    os.environ.get("AUVTUI_FUZZ_CASES") or (500 if os.environ.get("HYPOTHESIS_PROFILE") == "long" else 25)
)
CASE_SECONDS = 300  # a case running longer than this is a hang (2 shared cores, cold JIT)
COUNTS: Counter = Counter()
DURATIONS: list[float] = []


def _write_report() -> None:
    target = os.environ.get("AUVTUI_FUZZ_REPORT")
    if target and COUNTS:
        DURATIONS.sort()
        report = dict(
            COUNTS,
            cases=len(DURATIONS),
            seconds_total=round(sum(DURATIONS), 1),
            seconds_median=round(DURATIONS[len(DURATIONS) // 2], 3),
            seconds_max=round(DURATIONS[-1], 3),
        )
        Path(target).write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")


atexit.register(_write_report)


def _shrink(session: dict) -> dict:
    """The example made quick: short runs, one validation maneuver, no refinement."""
    for group in ("training", "validation"):
        for m in session.get(group) or []:
            if isinstance(m, dict) and "duration_s" in m:
                m["duration_s"] = min(float(m["duration_s"]), 24.0)
                for key in ("start_s",):
                    if key in m:
                        m[key] = min(float(m[key]), 2.0)
    if session.get("validation"):
        session["validation"] = session["validation"][:1]
    ident = session.get("identification")
    if isinstance(ident, dict):
        ident.pop("refine", None)
    return session


SESSIONS = {name: _shrink(yaml.safe_load(example_path(name).read_text())) for name in list_examples()}
VEHICLES = {p.stem: yaml.safe_load(p.read_text()) for p in sorted(models_dir().glob("*.yaml"))}
QUICK = {
    "version": 1,
    "training": [{"type": "zigzag", "amplitude_deg": 20, "duration_s": 24}],
    "validation": [{"type": "turning_circle", "rudder_deg": 25, "duration_s": 20}],
}

SPECIAL = [
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1e-308,
    0,
    -1,
    10**30,
    -(10**30),
    2**63,
    True,
    None,
    "",
    "garbage",
    "1e400",
    [],
    {},
    [1, 2, 3],
    {"x": 1},
    "x" * 5000,
    [[[[[[[[[[1]]]]]]]]]],
    0.5,
    1.0,
    -0.5,
    3,
    100,
]


def _paths(node, prefix=()):
    """Every (path, value) in a nested document."""
    yield prefix, node
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            yield from _paths(v, prefix + (k,))


def _set(doc, path, value):
    if not path:
        return value
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return doc


def _delete(doc, path):
    if path:
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        del parent[path[-1]]
    return doc


@st.composite
def mutated(draw, docs):
    """(kind, file text) of a mutated copy of one of ``docs``."""
    name = draw(st.sampled_from(sorted(docs)))
    doc = json.loads(json.dumps(docs[name]))  # deep copy
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(doc)]
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["value", "value", "value", "delete", "unknown", "nest"]))
        if op == "value":
            doc = _set(doc, path, draw(st.sampled_from(SPECIAL)))
        elif op == "delete" and path:
            doc = _delete(doc, path)
        elif op == "unknown":
            target = doc
            for key in path:
                target = target[key]
            if isinstance(target, dict):
                target[draw(st.sampled_from(["bogus", "Speed_kn", "nan", "1"]))] = 1
        elif op == "nest":
            doc = _set(doc, path, [[[[{"deep": [[[[1]]]]}]]]])
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True) if not isinstance(doc, str) else doc
    text_op = draw(
        st.sampled_from(
            ["none", "none", "duplicate", "alias", "merge", "garbage", "truncate", "deep", "bomb"]
        )
    )
    lines = text.splitlines()
    if text_op == "duplicate" and lines:
        k = draw(st.integers(0, len(lines) - 1))
        lines.insert(k, lines[k])
    elif text_op == "alias":
        lines = ["anchor_: &a [1, 2, {x: .nan}]"] + lines + ["extra_: *a"]
    elif text_op == "merge":
        lines = ["base_: &b {dt: 0.02, seed: 3}"] + lines + ["m_:", "  <<: *b", "  dt: 0.01"]
    elif text_op == "garbage" and lines:
        k = draw(st.integers(0, len(lines) - 1))
        lines[k] = lines[k][: draw(st.integers(0, 40))] + draw(
            st.sampled_from(
                ["\t:", "[", "{{", ": :", "!!python/object:os.system x", "\x00", "&", "*nope", "'"]
            )
        )
    elif text_op == "truncate":
        text = "\n".join(lines)
        return name, text[: draw(st.integers(0, len(text)))]
    elif text_op == "deep":
        lines.append("deep_: " + "[" * 300 + "]" * 300)
    elif text_op == "bomb":
        lines += ["b0_: &b0 [x,x,x,x,x,x,x,x,x]"] + [
            f"b{k}_: &b{k} [" + ",".join([f"*b{k - 1}"] * 9) + "]" for k in range(1, 9)
        ]
    return name, "\n".join(lines) + "\n"


class _Hang(BaseException):  # not caught by the CLI's one-line handler
    pass


def _on_alarm(signum, frame):
    raise _Hang()


def run_case(tmp: Path, session_text: str, vehicle_text: str | None = None) -> tuple[int, str]:
    session = tmp / "session.yaml"
    session.write_text(session_text, encoding="utf-8", errors="surrogatepass")
    if vehicle_text is not None:
        (tmp / "vehicle.yaml").write_text(vehicle_text, encoding="utf-8", errors="surrogatepass")
    out = tmp / "out"
    err = io.StringIO()
    started = time.perf_counter()
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.alarm(CASE_SECONDS)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(["--batch", "--quiet", "--no-plots", str(session), "--out", str(out)])
    except _Hang:
        COUNTS["hangs"] += 1
        raise AssertionError(f"hang: more than {CASE_SECONDS} s") from None
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        DURATIONS.append(time.perf_counter() - started)
    text = err.getvalue()
    COUNTS[f"exit_{code}"] += 1
    if "Traceback" in text:
        COUNTS["tracebacks"] += 1
    if "internal error" in text:
        COUNTS["internal_errors"] += 1
    assert code in (0, 1, 2), (code, text)
    assert "Traceback" not in text and "internal error" not in text, text
    if code == 2:
        assert len(text.strip().splitlines()) == 1, text
    if out.exists():
        for path in out.rglob("*"):
            if not path.is_file():
                continue
            body = path.read_text()
            if path.suffix == ".yaml":
                found = [w for w in (".nan", ".inf", ".NaN", ".Inf") if w in body]
            elif path.suffix == ".csv":
                found = sorted(
                    {
                        f
                        for line in body.splitlines()[1:]
                        for f in line.split(",")
                        if f.strip().lower() in ("nan", "inf", "-inf", "+inf")
                    }
                )
            else:
                found = []
            if found:
                COUNTS["non_finite_files"] += 1
            assert not found, (path.name, found)
    return code, text


FUZZ = settings(
    max_examples=CASES,
    deadline=None,
    derandomize=CASES <= 25,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)


@pytest.mark.fuzz
@FUZZ
@given(case=mutated(SESSIONS))
@pytest.mark.slow
def test_fuzzed_example_sessions(tmp_path_factory, case):
    _, text = case
    run_case(tmp_path_factory.mktemp("fuzz"), text)


@pytest.mark.fuzz
@FUZZ
@given(case=mutated(VEHICLES))
@pytest.mark.slow
def test_fuzzed_vehicle_files(tmp_path_factory, case):
    _, text = case
    session = yaml.safe_dump(dict(QUICK, vehicle="./vehicle.yaml"), sort_keys=False)
    run_case(tmp_path_factory.mktemp("fuzz"), session, vehicle_text=text)
