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
from .guard import check_regular, library_errors
from .raw import RawLog, Series

NAME_LISTS = ("columns", "names", "channels", "header", "labels")
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
MAT73_EXTRA = "auvtui[mat73]"
MAX_DEPTH = 32  # struct nesting (and cell references) followed in a v7.3 file
#: a dataset declaring more bytes than this and than RATIO_LIMIT times the file's size is not
#: read (a sparse or corrupt file: reading it would take the memory, not the data)
BIG_DATASET_BYTES = 64 << 20
RATIO_LIMIT = 1000
_ALLOWED5 = "a .mat file saved by MATLAB (v5, v7 or v7.3) or scipy.io.savemat"
_ALLOWED73 = "a .mat file saved by MATLAB with -v7.3"


def is_mat73(path: Path) -> bool:
    """An HDF5 file (MATLAB v7.3 puts the signature after a 512-byte header)."""
    with open(path, "rb") as f:
        head = f.read(2048 + 8)
    if head.startswith(b"MATLAB 7.3") or head[124:128] in (b"\x00\x02IM", b"\x02\x00MI"):
        return True
    return any(head[k : k + 8] == HDF5_SIGNATURE for k in (0, 512, 1024, 2048))


class Catalog:
    """The variables of a .mat file by (dotted) name, read only when asked for: ``shape`` and
    ``kind`` come from the file's index, ``load`` reads one variable."""

    def __init__(self, source: str, fmt: str, notes: list[str]) -> None:
        self.source = source
        self.format = fmt
        self.notes = notes
        self.shapes: dict[str, tuple[int, ...]] = {}
        self.kinds: dict[str, str] = {}  # numeric, text, other
        self.cache: dict[str, Any] = {}

    def names(self) -> list[str]:
        return list(self.shapes)

    def load(self, name: str) -> Any:
        if name not in self.cache:
            self.cache[name] = self._load(name)
        return self.cache[name]

    def _load(self, name: str) -> Any:  # pragma: no cover - overridden
        raise NotImplementedError

    def close(self) -> None:
        self.cache.clear()


class Mat5Catalog(Catalog):
    """A v4/v5/v7 file through scipy.io: ``whosmat`` for the index, ``loadmat`` of the
    variables needed (a struct is read whole, its fields becoming ``struct.field``)."""

    def __init__(self, path: Path, source: str, notes: list[str]) -> None:
        super().__init__(source, "mat", notes)
        import scipy.io

        self.path = path
        with library_errors(source, "not a readable MATLAB .mat file", _ALLOWED5, notes):
            whos = scipy.io.whosmat(path)
        structs = []
        for entry in whos:
            name, shape, cls = entry[0], tuple(int(k) for k in entry[1]), str(entry[2])
            if name.startswith("__"):
                continue
            if cls == "struct":
                structs.append(name)
                continue
            self.shapes[name] = _squeezed(shape)
            self.kinds[name] = (
                "numeric" if cls in _NUMERIC_CLASSES else "text" if cls in ("char", "cell") else "other"
            )
        if structs:
            for name, value in _flatten(self._read(structs)).items():
                self.cache[name] = value
                self.shapes[name] = tuple(np.shape(value))
                self.kinds[name] = _kind_of(value)

    def _read(self, names: list[str]) -> dict[str, Any]:
        import scipy.io

        with library_errors(self.source, "not a readable MATLAB .mat file", _ALLOWED5, self.notes):
            data = scipy.io.loadmat(self.path, squeeze_me=True, simplify_cells=True, variable_names=names)
        return {k: v for k, v in data.items() if not k.startswith("__")}

    def _load(self, name: str) -> Any:
        return self._read([name]).get(name)


_NUMERIC_CLASSES = frozenset(
    ("double", "single", "logical", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64")
)


def _squeezed(shape: tuple[int, ...]) -> tuple[int, ...]:
    """The shape as ``squeeze_me`` reads the variable."""
    return tuple(k for k in shape if k != 1)


def _kind_of(value: Any) -> str:
    if _numeric(value) is not None:
        return "numeric"
    if isinstance(value, str) or _is_name_list(value):
        return "text"
    return "other"


class Mat73Catalog(Catalog):
    """A v7.3 (HDF5) file through h5py: the index from the datasets' shapes and MATLAB_class
    attributes (groups are structs, followed to :data:`MAX_DEPTH`, each group once), a dataset
    read only when a channel or a column list needs it."""

    def __init__(self, path: Path, source: str, size: int, notes: list[str]) -> None:
        super().__init__(source, "mat73", notes)
        try:
            import h5py
        except ImportError:
            raise InputError(
                f"MATLAB v7.3 (HDF5) files need h5py: pip install '{MAT73_EXTRA}'",
                source=source,
                allowed="a v5/v7 .mat file, or install the extra",
            ) from None
        self.size = size
        self.nodes: dict[str, Any] = {}
        with library_errors(source, "not a readable MATLAB v7.3 file", _ALLOWED73, notes):
            self.file = h5py.File(path, "r")
            try:
                self._walk(self.file, "", 0, set())
            except BaseException:
                self.file.close()
                raise

    def _walk(self, group: Any, prefix: str, depth: int, seen: set[Any]) -> None:
        import h5py

        key = group.id.__hash__() if prefix else None
        if key is not None:
            if key in seen:
                return  # a group reached twice (a link to an enclosing group)
            seen.add(key)
        if depth > MAX_DEPTH:
            raise InputError(
                f"structs nested deeper than {MAX_DEPTH} levels at '{prefix.rstrip('.')}'",
                source=self.source,
                allowed="a MATLAB struct of channels",
            )
        for k in group:
            if k.startswith("#"):
                continue
            node = group.get(k)
            name = f"{prefix}{k}"
            if isinstance(node, h5py.Group):
                self._walk(node, name + ".", depth + 1, seen)
            elif isinstance(node, h5py.Dataset):
                self.nodes[name] = node
                cls = node.attrs.get("MATLAB_class", b"")
                cls = cls.decode(errors="replace") if isinstance(cls, bytes) else str(cls)
                shape = tuple(int(n) for n in node.shape)
                if cls in ("char", "cell") or node.dtype == h5py.ref_dtype:
                    self.kinds[name] = "text"
                elif node.dtype.kind in "fiub":
                    self.kinds[name] = "numeric"
                else:
                    self.kinds[name] = "other"
                # MATLAB stores column-major: an n x k matrix is a k x n dataset
                self.shapes[name] = _squeezed(tuple(reversed(shape)))

    def _load(self, name: str) -> Any:
        node = self.nodes[name]
        declared = int(np.prod(node.shape, dtype=np.float64)) * int(node.dtype.itemsize or 1)
        if declared > BIG_DATASET_BYTES and declared > RATIO_LIMIT * max(self.size, 1):
            raise InputError(
                f"variable '{name}' declares {int(np.prod(node.shape, dtype=np.float64))} values "
                f"({declared / 1e9:.3g} GB) in a file of {self.size} bytes: a sparse or corrupt file",
                source=self.source,
                field=name,
                allowed="a .mat file holding the data it declares",
            )
        with library_errors(self.source, f"variable '{name}' cannot be read", _ALLOWED73, self.notes):
            return h5_value(self.file, node)

    def close(self) -> None:
        super().close()
        with library_errors(self.source, "not a readable MATLAB v7.3 file", _ALLOWED73, self.notes):
            self.file.close()


def read_mat_log(path: Path, source: str, columns: Mapping[str, str], variable: str | None) -> RawLog:
    """Read the index, find the layout, read the variables the channels need."""
    size = check_regular(path, source)
    if size == 0:
        raise InputError("the log is empty", source=source, allowed="a MATLAB .mat file")
    notes: list[str] = []
    with library_errors(source, "not a readable MATLAB .mat file", _ALLOWED5, notes):
        v73 = is_mat73(path)
    catalog: Catalog = Mat73Catalog(path, source, size, notes) if v73 else Mat5Catalog(path, source, notes)
    try:
        names_var = _names_variable(catalog, variable)
        if variable is not None or names_var is not None:
            raw = _from_matrix(catalog, names_var, variable, source, catalog.format, columns)
        else:
            raw = _from_arrays(catalog, source, catalog.format, columns)
    finally:
        catalog.close()
    raw.notes = notes
    return raw


def scan_mat(
    path: Path, source: str, columns: Mapping[str, str], variable: str | None
) -> tuple[dict[str, int], np.ndarray]:
    """(channel -> samples, the time vector) from the index and the time variable alone."""
    size = check_regular(path, source)
    if size == 0:
        raise InputError("the log is empty", source=source, allowed="a MATLAB .mat file")
    notes: list[str] = []
    with library_errors(source, "not a readable MATLAB .mat file", _ALLOWED5, notes):
        v73 = is_mat73(path)
    catalog: Catalog = Mat73Catalog(path, source, size, notes) if v73 else Mat5Catalog(path, source, notes)
    try:
        names_var = _names_variable(catalog, variable)
        if variable is not None or names_var is not None:
            raw = _from_matrix(catalog, names_var, variable, source, catalog.format, columns)
        else:
            raw = _from_arrays(catalog, source, catalog.format, columns, time_only=True)
    finally:
        catalog.close()
    if "t" not in raw.series:
        raise InputError("required channel 't' is missing", source=source, field="t", allowed="a time vector")
    n = int(raw.series["t"].t.size)
    return {ch: n for ch in raw.columns if ch != "t"}, raw.series["t"].t


def h5_value(f: Any, node: Any, depth: int = 0) -> Any:
    """A v7.3 node as numpy / str / list / dict, MATLAB's column-major order undone (cell
    references followed to :data:`MAX_DEPTH`)."""
    import h5py

    if depth > MAX_DEPTH:
        raise InputError(
            f"cell references nested deeper than {MAX_DEPTH} levels", allowed="a MATLAB cell array"
        )
    if isinstance(node, h5py.Group):
        return {k: h5_value(f, node[k], depth + 1) for k in node if not k.startswith("#")}
    cls = node.attrs.get("MATLAB_class", b"")
    cls = cls.decode(errors="replace") if isinstance(cls, bytes) else str(cls)
    if node.attrs.get("MATLAB_empty", 0):
        return np.zeros(0)
    data = node[()]
    if cls == "char":
        arr = np.asarray(data, dtype=np.uint16).T
        if arr.ndim == 2 and arr.shape[0] > 1:
            return ["".join(map(chr, row)).rstrip() for row in arr]
        return "".join(map(chr, arr.ravel()))
    if cls == "cell" or (isinstance(data, np.ndarray) and data.dtype == h5py.ref_dtype):
        return [h5_value(f, f[ref], depth + 1) for ref in np.asarray(data).T.ravel()]
    if isinstance(data, np.ndarray):
        return np.squeeze(data.T) if data.ndim == 2 and 1 in data.shape else data.T
    return data


def _flatten(variables: Mapping[str, Any], prefix: str = "", depth: int = 0) -> dict[str, Any]:
    """Struct fields as dotted names ``nav.psi``."""
    out: dict[str, Any] = {}
    if depth > MAX_DEPTH:
        return out
    for k, v in variables.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + ".", depth + 1))
        else:
            out[name] = v
    return out


def _is_name_list(v: Any) -> bool:
    if isinstance(v, np.ndarray) and v.dtype.kind in "US":
        return True
    if isinstance(v, np.ndarray) and v.dtype == object:
        v = list(v.ravel())
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(isinstance(x, str) for x in v)


def _names_variable(catalog: Catalog, variable: str | None) -> str | None:
    candidates = ([f"{variable}_{n}" for n in NAME_LISTS] if variable else []) + list(NAME_LISTS)
    for name in candidates:
        if catalog.kinds.get(name) == "text" and _is_name_list(catalog.load(name)):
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
    catalog: Catalog,
    names_var: str | None,
    variable: str | None,
    source: str,
    fmt: str,
    columns: Mapping[str, str],
) -> RawLog:
    numeric2d = [k for k in catalog.names() if catalog.kinds[k] == "numeric" and len(catalog.shapes[k]) == 2]
    if variable is not None:
        if variable not in catalog.shapes:
            raise InputError(
                f"no variable '{variable}' in the .mat file",
                source=source,
                field="variable",
                allowed="one of: " + ", ".join(sorted(catalog.names()))[:300],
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
        k = len(_name_list(catalog.load(names_var)))
        fits = [n for n in numeric2d if k in catalog.shapes[n]]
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
    names = _name_list(catalog.load(names_var))
    loaded = _numeric(catalog.load(matrix_name))
    if loaded is None or loaded.ndim != 2:
        raise InputError(
            f"variable '{matrix_name}' is not a numeric matrix",
            source=source,
            field="variable",
            allowed="a 2-D numeric matrix, one column per channel",
        )
    matrix = loaded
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


def _from_arrays(
    catalog: Catalog, source: str, fmt: str, columns: Mapping[str, str], time_only: bool = False
) -> RawLog:
    numeric = {k for k in catalog.names() if catalog.kinds[k] == "numeric"}
    mapping = _map(catalog.names(), columns, source, "a variable of the file", numeric=numeric)
    if "t" not in mapping:
        return _raw(source, fmt, {}, mapping, sorted(numeric), 0)

    def vector(ch: str, var: str) -> np.ndarray:
        values = _numeric(catalog.load(var))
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
        return np.ascontiguousarray(values.ravel())

    t = vector("t", mapping["t"])
    series = {}
    for ch, var in mapping.items():
        if time_only and ch != "t":
            continue
        values = t if ch == "t" else vector(ch, var)
        if values.size != t.size:
            raise InputError(
                f"variable '{var}' has {values.size} samples, '{mapping['t']}' has {t.size}",
                source=source,
                field=ch,
                allowed="one value per time stamp",
            )
        series[ch] = Series(ch, t, values, f"variable '{var}'", _index_locator)
    return _raw(source, fmt, series, mapping, sorted(numeric), t.size)


def _index_locator(i: int) -> str:
    return f"index {int(i) + 1}"


def _map(
    names: list[str],
    columns: Mapping[str, str],
    source: str,
    what: str,
    numeric: set[str] | None = None,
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
