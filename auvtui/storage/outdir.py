"""The ``--out`` folder as one transaction: a lock, a temporary folder, a manifest.

A batch run writes every output file into a temporary folder beside ``--out``
(``.<name>.auvtui-tmp-XXXX`` in the same parent, so the final rename stays on one
file system) and renames that folder into place at the end. A folder that has
the name ``--out`` is therefore either absent or complete. ``manifest.json``
(written last) lists every file a run wrote, with its size and SHA-256, and says
``"complete": true``.

``--force`` into a non-empty folder cannot rename over it (the folder may hold
the user's own files). Then the run removes the files an earlier auvtui run
listed in that folder's manifest (regular files only, never through a symbolic
link, never outside the folder), first rewriting the manifest as
``"complete": false`` with the old and new names, moves the new files in, and
writes the final manifest last: an interrupted commit leaves a manifest that says
it is incomplete and lists everything a later ``--force`` may remove. A file in
the way that no manifest lists is the user's: the run is refused before any work.

A lock (``flock`` on ``.<name>.auvtui-lock`` beside ``--out``) is held from the
checks before the run to the end, so a second run on the same ``--out`` is
refused at once. New files and folders get the permissions the umask allows.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path, PurePosixPath
from typing import Any

from ..errors import InputError
from .fileio import fsync_folder, umask

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "auvtui-manifest-1"
# at most this many characters in one output file name (the file system allows 255 bytes)
MAX_NAME = 120
_TMP_TAG = ".auvtui-tmp-"
_LOCK_TAG = ".auvtui-lock"
_ALLOWED = "a new or empty folder, or --force to replace an earlier auvtui run's files"


class OutputError(OSError):
    """An OSError that always names its file in ``str()``."""


def os_error(exc: OSError, path: os.PathLike | str) -> OSError:
    """``exc`` with ``path`` as its file name when it had none."""
    if getattr(exc, "filename", None):
        return exc
    return OutputError(exc.errno or errno.EIO, exc.strerror or str(exc), os.fspath(path))


def describe_os_error(exc: OSError) -> str:
    """One line: ``<file>: <reason>`` (and the second file of a rename)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    name = getattr(exc, "filename", None)
    other = getattr(exc, "filename2", None)
    if name and other:
        return f"{name} -> {other}: {reason}"
    return f"{name}: {reason}" if name else reason


def _is_plain_relative(rel: str) -> bool:
    p = PurePosixPath(rel)
    return (
        bool(rel)
        and not p.is_absolute()
        and ".." not in p.parts
        and "." not in p.parts
        and "\\" not in rel
        and "\0" not in rel
    )


def _under_without_links(root: Path, rel: str) -> Path | None:
    """``root/rel`` if every folder on the way is a real folder (no symbolic link)
    and the file itself is a regular file, not a link; else None."""
    if not _is_plain_relative(rel):
        return None
    here = root
    parts = PurePosixPath(rel).parts
    for part in parts[:-1]:
        here = here / part
        try:
            st = os.lstat(here)
        except OSError:
            return None
        if not stat.S_ISDIR(st.st_mode):
            return None
    target = here / parts[-1]
    try:
        st = os.lstat(target)
    except OSError:
        return None
    return target if stat.S_ISREG(st.st_mode) else None


def read_manifest(folder: Path) -> dict | None:
    """The manifest of an earlier run in ``folder`` (None: none, or not ours)."""
    path = folder / MANIFEST
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > 16 * 1024 * 1024:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or data.get("format") != MANIFEST_FORMAT:
        return None
    files = data.get("files")
    if not isinstance(files, list) or not all(
        isinstance(f, dict) and isinstance(f.get("path"), str) for f in files
    ):
        return None
    return data


def _listed(manifest: dict | None) -> set[str]:
    if not manifest:
        return set()
    return {f["path"] for f in manifest["files"] if _is_plain_relative(f["path"])} | {MANIFEST}


def _all_files(folder: Path) -> list[str]:
    """Relative paths of everything below ``folder`` (links not followed)."""
    out = []
    for dirpath, dirnames, filenames in os.walk(folder, followlinks=False):
        rel_dir = os.path.relpath(dirpath, folder)
        for name in filenames + [d for d in dirnames if os.path.islink(os.path.join(dirpath, d))]:
            out.append(PurePosixPath(name if rel_dir == "." else f"{rel_dir}/{name}").as_posix())
    return sorted(out)


@contextmanager
def signals_blocked() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back during a short critical step (the commit):
    they are delivered when it is over."""
    sigs = {signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", signal.SIGTERM)}
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def package_folders() -> tuple[Path, ...]:
    """The folders auvtui is installed in (the package, its vehicle files), resolved."""
    import auvtui
    import auvtui.models

    return tuple(
        Path(os.path.realpath(Path(m.__file__).parent)) for m in (auvtui, auvtui.models) if m.__file__
    )


def package_folder_of(path: os.PathLike | str) -> Path | None:
    """The installed package folder that ``path`` is or lies in (symbolic links resolved),
    else None: no run writes into the installed package."""
    real = Path(os.path.realpath(path))
    for root in package_folders():
        if real == root or root in real.parents:
            return root
    return None


class OutputFolder:
    """One run's claim on ``--out``: :meth:`prepare` (checks and lock, before any
    work), :meth:`write` (everything, then the commit), :meth:`release`."""

    def __init__(self, out: os.PathLike | str, force: bool = False) -> None:
        self.given = Path(out)
        self.force = force
        from ..checks import expand_user

        self.out = Path(os.path.abspath(expand_user(out, "--out")))
        self.lock_fd: int | None = None
        self.lock_path: Path | None = None
        self.manifest: dict | None = None
        self.existing: list[str] = []

    # ---- before the run -------------------------------------------------------------
    def prepare(self, names: list[str] | None = None) -> None:
        """Refuse a bad ``--out`` (InputError) and take the lock. ``names``: the
        relative file names the run will write, checked for length and collisions."""
        out = self.out
        if os.path.islink(out):
            target = Path(os.path.realpath(out))
            if not target.is_dir():
                raise InputError(
                    f"{self.given} is a symbolic link to {target}, not a folder",
                    field="--out",
                    allowed=_ALLOWED,
                )
            self.out = out = target
        if out.exists() and not out.is_dir():
            raise InputError(f"{self.given} exists and is not a folder", field="--out", allowed=_ALLOWED)
        own = package_folder_of(out)
        if own is not None:
            raise InputError(
                f"{self.given} is inside auvtui's own installed files ({own}); nothing was written",
                field="--out",
                allowed="a folder outside the installed package (--force does not change this)",
            )
        parent = out.parent
        first = next((p for p in [parent, *parent.parents] if p.exists()), None)
        if first is None or not first.is_dir() or not os.access(first, os.W_OK | os.X_OK):
            raise InputError(
                f"cannot create or write {self.given}", field="--out", allowed="a folder in a writable place"
            )
        if names is not None:
            self._check_lengths(names, first)
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(
                f"cannot create {parent}: {exc.strerror or exc}",
                field="--out",
                allowed="a folder in a writable place",
            ) from None
        if len(out.name.encode()) + len(_TMP_TAG) + 12 > 255:
            raise InputError(
                f"the folder name {out.name[:40]!r}... is too long ({len(out.name)} characters)",
                field="--out",
                allowed="a folder name of at most 200 characters",
            )
        self._lock()
        self._remove_stale_temporaries()
        if out.is_dir():
            try:
                self.existing = _all_files(out)
            except OSError as exc:
                self.release()
                raise InputError(
                    f"cannot read {self.given}: {exc.strerror or exc}", field="--out", allowed=_ALLOWED
                ) from None
            if self.existing and not self.force:
                self.release()
                raise InputError(
                    f"{self.given} is not empty; nothing was written",
                    field="--out",
                    allowed="a new or empty folder, or --force to replace the files "
                    "of an earlier auvtui run in it",
                )
            self.manifest = read_manifest(out) if self.existing else None
        if names is not None:
            self._check_collisions(names)

    def _check_lengths(self, names: list[str], existing_parent: Path) -> None:
        """Every file name and path short enough for the file system (before any work)."""
        try:
            limit = os.pathconf(existing_parent, "PC_PATH_MAX")
            name_max = os.pathconf(existing_parent, "PC_NAME_MAX")
        except (OSError, ValueError, AttributeError):
            limit, name_max = 4096, 255
        for rel in names:
            for part in PurePosixPath(rel).parts:
                if len(part.encode()) > name_max:
                    raise InputError(
                        f"output file name {part[:60]!r}... is too long",
                        field="--out",
                        allowed=f"names of at most {name_max} bytes",
                    )
            # the temporary folder's name is up to 24 bytes longer than --out's
            if len(str(self.out / rel).encode()) + 24 >= limit:
                raise InputError(
                    f"the path {str(self.out / rel)[:60]!r}... is too long "
                    f"({len(str(self.out / rel).encode())} bytes)",
                    field="--out",
                    allowed=f"a folder whose file paths stay under {limit - 24} bytes",
                )

    def _check_collisions(self, names: list[str]) -> None:
        """With --force: no new file in the way of a file no earlier run listed."""
        if not self.existing:
            return
        listed = _listed(self.manifest)
        for rel in list(names) + [MANIFEST]:
            here = self.out
            parts = PurePosixPath(rel).parts
            for k, part in enumerate(parts):
                here = here / part
                if not os.path.lexists(here):
                    break
                sub = PurePosixPath(*parts[: k + 1]).as_posix()
                last = k == len(parts) - 1
                if (not last and (os.path.islink(here) or not here.is_dir())) or (last and sub not in listed):
                    self.release()
                    kind = "a symbolic link" if os.path.islink(here) else "in the way"
                    raise InputError(
                        f"{self.given / sub} is {kind} and no earlier auvtui run "
                        "listed it in its manifest; nothing was written",
                        field="--force",
                        allowed="move it away, or choose another --out",
                    )

    def _lock(self) -> None:
        import fcntl

        path = self.out.parent / f".{self.out.name}{_LOCK_TAG}"
        for _ in range(10):
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
            except OSError as exc:
                raise InputError(
                    f"cannot create the lock {path}: {exc.strerror or exc}",
                    field="--out",
                    allowed="a folder in a writable place",
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                try:
                    other = os.pread(fd, 64, 0).decode("ascii", "replace").strip()
                finally:
                    os.close(fd)
                who = f" (process {other})" if other.isdigit() else ""
                raise InputError(
                    f"another auvtui run is writing to {self.given}{who}; nothing was written",
                    field="--out",
                    allowed="one run per folder at a time",
                ) from None
            # the file may have been removed by the run that held it: lock the one on disk
            try:
                same = os.path.samestat(os.fstat(fd), os.lstat(path))
            except OSError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, str(os.getpid()).encode(), 0)
                self.lock_fd, self.lock_path = fd, path
                return
            os.close(fd)
        raise InputError(f"cannot lock {path}", field="--out", allowed="one run per folder at a time")

    def _remove_stale_temporaries(self) -> None:
        """Temporary folders of an earlier run on this --out that was killed (we hold the lock)."""
        prefix = f".{self.out.name}{_TMP_TAG}"
        try:
            entries = list(os.scandir(self.out.parent))
        except OSError:
            return
        for entry in entries:
            if entry.name.startswith(prefix) and entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path, ignore_errors=True)

    def release(self) -> None:
        if self.lock_fd is None:
            return
        try:
            if self.lock_path is not None:
                os.unlink(self.lock_path)
        except OSError:
            pass
        os.close(self.lock_fd)
        self.lock_fd = None

    # ---- the run's files --------------------------------------------------------------
    def write(self, files: Mapping[str, object], writer: Callable[[Path, Any], object]) -> list[Path]:
        """Write ``files`` (relative name -> content) with ``writer(path, content)``
        into a temporary folder, then commit; returns the final paths."""
        mask = umask()
        tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}{_TMP_TAG}", dir=self.out.parent))
        try:
            entries = []
            for rel, content in files.items():
                if not _is_plain_relative(rel) or rel == MANIFEST:
                    raise ValueError(f"bad output name {rel!r}")
                path = tmp / rel
                try:
                    path.parent.mkdir(parents=True, exist_ok=True, mode=0o777)
                    writer(path, content)
                except OSError as exc:  # name the file as the user will know it
                    raise OutputError(
                        exc.errno or errno.EIO, exc.strerror or str(exc), str(self.out / rel)
                    ) from None
                entries.append(self._entry(path, rel))
            for folder in [tmp, *{(tmp / rel).parent for rel in files}]:
                os.chmod(folder, 0o777 & ~mask)
            with signals_blocked():
                self._commit(tmp, entries, mask)
        finally:
            with signals_blocked():
                if tmp.exists():
                    shutil.rmtree(tmp, ignore_errors=True)
        return [self.out / e["path"] for e in entries]

    @staticmethod
    def _entry(path: Path, rel: str) -> dict:
        digest = hashlib.sha256()
        size = 0
        with open(path, "rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
                size += len(block)
        return {"path": rel, "size": size, "sha256": digest.hexdigest()}

    def _manifest_text(self, entries: list[dict], complete: bool) -> str:
        from .. import __version__

        return (
            json.dumps(
                {
                    "format": MANIFEST_FORMAT,
                    "tool": f"auvtui {__version__}",
                    "complete": complete,
                    "files": entries,
                },
                indent=1,
            )
            + "\n"
        )

    def _write_manifest(self, folder: Path, entries: list[dict], complete: bool, mask: int) -> None:
        from .fileio import atomic_write_text

        path = folder / MANIFEST
        try:
            atomic_write_text(path, self._manifest_text(entries, complete), mode=0o666 & ~mask)
        except OSError as exc:
            raise os_error(exc, self.out / MANIFEST) from None

    def _commit(self, tmp: Path, entries: list[dict], mask: int) -> None:
        out = self.out
        if not os.path.lexists(out) or (out.is_dir() and not any(out.iterdir())):
            self._write_manifest(tmp, entries, True, mask)
            fsync_folder(tmp)
            try:
                os.rename(tmp, out)  # replaces an empty folder; refuses a non-empty one
            except OSError as exc:
                if exc.errno in (errno.ENOTEMPTY, errno.EEXIST):
                    raise InputError(
                        f"{self.given} was filled by someone else during the run; nothing was written",
                        field="--out",
                        allowed=_ALLOWED,
                    ) from None
                raise os_error(exc, out) from None
            fsync_folder(out.parent)
            return
        # --force into an earlier run's folder: old listed files out, new ones in
        listed = sorted(_listed(self.manifest) - {MANIFEST})
        pending = entries + [{"path": p} for p in listed if p not in {e["path"] for e in entries}]
        self._write_manifest(out, pending, False, mask)
        fsync_folder(out)
        for rel in listed:
            victim = _under_without_links(out, rel)
            if victim is not None:
                try:
                    os.unlink(victim)
                except FileNotFoundError:
                    pass
                except OSError as exc:
                    raise os_error(exc, victim) from None
        for e in entries:
            rel = e["path"]
            target = out / rel
            here = out
            for part in PurePosixPath(rel).parts[:-1]:
                here = here / part
                if os.path.islink(here):
                    raise InputError(
                        f"{here} became a symbolic link during the run",
                        field="--out",
                        allowed="folders, not links, inside --out",
                    )
                if not here.exists():
                    try:
                        here.mkdir(mode=0o777)
                    except OSError as exc:
                        raise os_error(exc, here) from None
            try:
                os.replace(tmp / rel, target)
            except OSError as exc:
                raise os_error(exc, target) from None
        for folder in {(out / e["path"]).parent for e in entries}:
            fsync_folder(folder)
        self._write_manifest(out, entries, True, mask)
        fsync_folder(out)
