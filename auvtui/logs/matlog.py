"""MATLAB trial logs: ``.mat`` v5 (and v4) through scipy, v7.3 (HDF5) through h5py.

Two layouts are read:

* one array per channel: variables named ``t``, ``u``, ``r`` ... (or mapped with ``columns:``;
  a struct field is named ``nav.psi``);
* one matrix plus a column list: a 2-D numeric variable (n samples x k channels) and a list of k
  names in a variable called ``columns``, ``names``, ``channels``, ``header`` or ``labels`` (or
  ``<matrix>_columns``); ``variable=`` names the matrix when the file holds several.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .channels import CANONICAL
from .raw import RawLog, Series

NAME_LISTS = ("columns", "names", "channels", "header", "labels")
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
MAT73_EXTRA = "auvtui[mat73]"


def is_mat73(path: Path) -> bool:
    """An HDF5 file (MATLAB v7.3 puts the signature after a 512-byte header)."""
    with open(path, "rb") as f:
        head = f.read(2048 + 8)
    if head.startswith(b"MATLAB 7.3"):
        return True
    return any(head[k : k + 8] == HDF5_SIGNATURE for k in (0, 512, 1024, 2048))


def read_mat_log(path: Path, source: str, columns: Mapping[str, str], variable: str | None) -> RawLog:
    """Read the variables, find the layout, map the channels."""
    size = path.stat().st_size
    if size == 0:
        raise InputError("the log is empty", source=source, allowed="a MATLAB .mat file")
    if is_mat73(path):
        variables = _load_mat73(path, source)
        fmt = "mat73"
    else:
        variables = _load_mat5(path, source)
        fmt = "mat"
    flat = _flatten(variables)
    names_var = _names_variable(flat, variable)
    if variable is not None or names_var is not None:
        return _from_matrix(flat, names_var, variable, source, fmt, columns)
    return _from_arrays(flat, source, fmt, columns)


def _load_mat5(path: Path, source: str) -> dict[str, Any]:
    import scipy.io

    try:
        data = scipy.io.loadmat(path, squeeze_me=True, simplify_cells=True)
    except NotImplementedError:  # a v7.3 file scipy recognised first
        return _load_mat73(path, source)
    except (ValueError, TypeError, OSError, KeyError, IndexError) as err:
        raise InputError(
            f"not a readable MATLAB .mat file ({str(err).splitlines()[0][:120]})",
            source=source,
            allowed="a .mat file saved by MATLAB (v5, v7 or v7.3) or scipy.io.savemat",
        ) from None
    return {k: v for k, v in data.items() if not k.startswith("__")}


def _load_mat73(path: Path, source: str) -> dict[str, Any]:
    try:
        import h5py
    except ImportError:
        raise InputError(
            f"MATLAB v7.3 (HDF5) files need h5py: pip install '{MAT73_EXTRA}'",
            source=source,
            allowed="a v5/v7 .mat file, or install the extra",
        ) from None
    try:
        with h5py.File(path, "r") as f:
            return {k: h5_value(f, f[k]) for k in f if not k.startswith("#")}
    except OSError as err:
        raise InputError(
            f"not a readable MATLAB v7.3 file ({str(err)[:120]})",
            source=source,
            allowed="a .mat file saved by MATLAB with -v7.3",
        ) from None


def h5_value(f: Any, node: Any) -> Any:
    """A v7.3 node as numpy / str / list / dict, MATLAB's column-major order undone."""
    import h5py

    if isinstance(node, h5py.Group):
        return {k: h5_value(f, node[k]) for k in node if not k.startswith("#")}
    cls = node.attrs.get("MATLAB_class", b"")
    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
    data = node[()]
    if cls == "char":
        arr = np.asarray(data, dtype=np.uint16).T
        if arr.ndim == 2 and arr.shape[0] > 1:
            return ["".join(map(chr, row)).rstrip() for row in arr]
        return "".join(map(chr, arr.ravel()))
    if cls == "cell" or (isinstance(data, np.ndarray) and data.dtype == h5py.ref_dtype):
        return [h5_value(f, f[ref]) for ref in np.asarray(data).T.ravel()]
    if isinstance(data, np.ndarray):
        return np.squeeze(data.T) if data.ndim == 2 and 1 in data.shape else data.T
    return data


def _flatten(variables: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Struct fields as dotted names ``nav.psi``."""
    out: dict[str, Any] = {}
    for k, v in variables.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _is_name_list(v: Any) -> bool:
    if isinstance(v, np.ndarray) and v.dtype.kind in "US":
        return True
    if isinstance(v, np.ndarray) and v.dtype == object:
        v = list(v.ravel())
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, str) for x in v)


def _names_variable(flat: Mapping[str, Any], variable: str | None) -> str | None:
    candidates = ([f"{variable}_{n}" for n in NAME_LISTS] if variable else []) + list(NAME_LISTS)
    for name in candidates:
        if name in flat and _is_name_list(flat[name]):
            return name
    return None


def _name_list(v: Any) -> list[str]:
    if isinstance(v, np.ndarray):
        v = list(v.ravel())
    return [str(x).strip() for x in v]


def _numeric(v: Any) -> np.ndarray | None:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return np.asarray([float(v)])
    if isinstance(v, np.ndarray) and v.dtype.kind in "fiub":
        return np.asarray(v, dtype=np.float64)
    return None


def _from_matrix(
    flat: Mapping[str, Any],
    names_var: str | None,
    variable: str | None,
    source: str,
    fmt: str,
    columns: Mapping[str, str],
) -> RawLog:
    numeric2d = {
        k: v for k, v in flat.items() if isinstance(v, np.ndarray) and v.ndim == 2 and v.dtype.kind in "fiu"
    }
    if variable is not None:
        if variable not in flat:
            raise InputError(
                f"no variable '{variable}' in the .mat file",
                source=source,
                field="variable",
                allowed="one of: " + ", ".join(sorted(flat))[:300],
            )
        if variable not in numeric2d:
            raise InputError(
                f"variable '{variable}' is not a numeric matrix",
                source=source,
                field="variable",
                allowed="a 2-D numeric matrix, one column per channel",
            )
        matrix_name = variable
    else:
        assert names_var is not None
        k = len(_name_list(flat[names_var]))
        fits = [n for n, v in numeric2d.items() if k in v.shape]
        if len(fits) != 1:
            raise InputError(
                f"'{names_var}' lists {k} names but {len(fits)} matrices have {k} columns",
                source=source,
                field="variable",
                allowed="name the matrix with variable: NAME"
                if fits
                else "a matrix with one column per listed name",
            )
        matrix_name = fits[0]
    if names_var is None:
        raise InputError(
            f"no column list for matrix '{matrix_name}'",
            source=source,
            field="variable",
            allowed="a variable " + ", ".join(NAME_LISTS) + f" or {matrix_name}_columns "
            "listing the matrix's column names",
        )
    names = _name_list(flat[names_var])
    matrix = np.asarray(numeric2d[matrix_name], dtype=np.float64)
    if matrix.shape[1] != len(names):
        if matrix.shape[0] == len(names):
            matrix = matrix.T
        else:
            raise InputError(
                f"matrix '{matrix_name}' is {matrix.shape[0]}x{matrix.shape[1]} but "
                f"'{names_var}' lists {len(names)} names",
                source=source,
                field=matrix_name,
                allowed="one column per listed name",
            )
    seen: dict[str, int] = {}
    for j, n in enumerate(names):
        if n in seen:
            raise InputError(
                f"column '{n}' is listed twice in '{names_var}'",
                source=source,
                field=names_var,
                allowed="each column named once",
            )
        seen[n] = j
    mapping = _map(names, columns, source, f"a column listed in '{names_var}'")

    def locate(i: int) -> str:
        return f"row {int(i) + 1} of '{matrix_name}'"

    if "t" not in mapping:
        return _raw(source, fmt, {}, mapping, names, matrix.shape[0])
    t = np.ascontiguousarray(matrix[:, seen[mapping["t"]]])
    series = {}
    for ch, col in mapping.items():
        values = t if ch == "t" else np.ascontiguousarray(matrix[:, seen[col]])
        series[ch] = Series(ch, t, values, f"{matrix_name} column '{col}'", locate)
    return _raw(source, fmt, series, mapping, names, matrix.shape[0])


def _from_arrays(flat: Mapping[str, Any], source: str, fmt: str, columns: Mapping[str, str]) -> RawLog:
    arrays = {k: v for k, v in flat.items() if _numeric(v) is not None}
    mapping = _map(list(flat), columns, source, "a variable of the file", numeric=arrays)
    if "t" not in mapping:
        return _raw(source, fmt, {}, mapping, list(arrays), 0)
    t = _numeric(flat[mapping["t"]])
    assert t is not None
    t = np.ascontiguousarray(t.ravel())
    series = {}
    for ch, var in mapping.items():
        values = t if ch == "t" else _numeric(flat[var])
        if values is None:
            raise InputError(
                f"variable '{var}' is not numeric",
                source=source,
                field=f"columns.{ch}",
                allowed="a numeric vector, one value per time stamp",
            )
        if values.ndim > 1 and min(values.shape) > 1:
            raise InputError(
                f"variable '{var}' is a {values.shape[0]}x{values.shape[1]} matrix",
                source=source,
                field=ch,
                allowed="a vector, one value per time stamp",
            )
        values = np.ascontiguousarray(values.ravel())
        if values.size != t.size:
            raise InputError(
                f"variable '{var}' has {values.size} samples, '{mapping['t']}' has {t.size}",
                source=source,
                field=ch,
                allowed="one value per time stamp",
            )
        series[ch] = Series(ch, t, values, f"variable '{var}'", _index_locator)
    return _raw(source, fmt, series, mapping, list(arrays), t.size)


def _index_locator(i: int) -> str:
    return f"index {int(i) + 1}"


def _map(
    names: list[str],
    columns: Mapping[str, str],
    source: str,
    what: str,
    numeric: Mapping[str, Any] | None = None,
) -> dict[str, str]:
    available = set(names)
    mapping: dict[str, str] = {}
    for ch, col in columns.items():
        if col not in available:
            shown = ", ".join(sorted(names))[:300]
            raise InputError(
                f"no variable or column '{col}' in the .mat file",
                source=source,
                field=f"columns.{ch}",
                allowed=f"{what}: {shown}",
            )
        mapping[ch] = col
    taken = set(mapping.values())
    for ch in CANONICAL:
        if ch not in mapping and ch in available and ch not in taken and (numeric is None or ch in numeric):
            mapping[ch] = ch
    return mapping


def _raw(
    source: str,
    fmt: str,
    series: dict[str, Series],
    mapping: dict[str, str],
    available: list[str],
    samples: int,
) -> RawLog:
    where = series["t"].where if "t" in series else "t"
    return RawLog(
        source=source,
        format=fmt,
        series=series,
        time_where=where,
        samples=samples,
        columns=dict(mapping),
        available=tuple(available),
    )
