"""The one layer through which fodesign reads its inputs and writes its outputs.

Writing: every file goes through :func:`write_bytes` (a new file in the same folder, then a
rename), so a failure leaves nothing half-written; a folder of outputs is assembled in a
temporary sibling by :func:`staged_directory` and moved into place only after every name in it
has been checked. :func:`check_output_dir` and :func:`check_output_file` run *before* any
computation, so a bad ``--out`` costs nothing; ``check_output_dir(..., files=, dirs=)`` also
checks the names a command will write there (a folder where a file goes, a file where a folder
goes, a symbolic link: refused with exit 2 before any work).

Confinement (issue 25): a folder passed to :func:`check_output_dir` becomes an output root.
Below it, every write walks the path one folder at a time with ``O_NOFOLLOW`` (``openat``), so
a symbolic link planted inside ``--out`` (``OUT/figures -> /elsewhere``, ``OUT/controls.png ->
FILE``) is refused, never followed; the root itself may be a link the user chose.

Reading: :func:`read_input` reads a user's file with a size limit checked before anything is
read or parsed (:data:`MAX_INPUT_BYTES`, stated in the error), and records it: a file read as
input is never replaced by an output (``fodesign sweep DIR/campaign.yaml --out DIR``).
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import json
import os
import secrets
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from fodesign.errors import OutputPathError, ScenarioError

__all__ = [
    "MAX_INPUT_BYTES", "check_output_dir", "check_output_file", "is_user_input", "path_problem",
    "read_input", "shown_path", "staged_directory", "write_bytes", "write_json", "write_text",
]  # fmt: skip

#: Largest input file (scenario, campaign, edge list) read: the built-in scenarios are a few
#: KB, a synthetic 1000-follower network ~0.5 MB; a 2 GB file is refused before it is read.
MAX_INPUT_BYTES = 16 * 2**20

_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_DIR = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)

#: Output roots (absolute, not resolved) -> the option that named them.
_ROOTS: dict[Path, str] = {}
#: Output files checked by :func:`check_output_file` (absolute) -> the option that named them.
_FILES: dict[Path, str] = {}
#: (device, inode, size, mtime) of every file read by :func:`read_input` in this process.
_INPUTS: set[tuple[int, int, int, int]] = set()


def _shown(path: str | Path, limit: int = 120) -> str:
    """A path for a message: quoted, its *tail* kept when long (the part that names it)."""
    text = str(path)
    return repr(text) if len(text) <= limit else repr("..." + text[-(limit - 3) :])


def _size(n: float) -> str:
    for unit, k in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{int(n)} bytes"


def _key(st: os.stat_result) -> tuple[int, int, int, int]:
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def path_problem(path: str | Path) -> str | None:
    """Why ``path`` cannot even be looked up (a component longer than the file system allows,
    a folder on the way that cannot be searched), or None: absent, or there, is no problem.

    ``Path.exists`` and ``Path.is_file`` raise for these (OSError: File name too long), which
    every entry point reported as an internal error (exit 70) for a path the user wrote.
    """
    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as exc:  # ENAMETOOLONG, EACCES on a parent, ELOOP...
        if exc.errno == errno.ELOOP:
            return None  # a link loop: as absent (pathlib's rule); writing it is refused later
        return exc.strerror or type(exc).__name__
    except ValueError as exc:  # an embedded NUL
        return str(exc)
    return None


def shown_path(path: str | Path) -> str:
    """The path as the user gave it, for a message: quoted, capped, its length when long."""
    text = str(path)
    return _shown(text) + (f" ({len(text)} characters)" if len(text) > 120 else "")


# ----------------------------------------------------------------------------- reading
def read_input(path: str | Path, field: str, *, limit: int = MAX_INPUT_BYTES,
               what: str = "file", encoding: str = "utf-8") -> str:  # fmt: skip
    """The text of the user's file ``path``, refused above ``limit`` bytes before it is read.

    Only a regular file is read (a FIFO or ``/dev/zero`` is refused, opened without blocking);
    the file is recorded so that no output ever replaces it (:func:`is_user_input`).

    Raises
    ------
    ScenarioError
        On ``field``: unreadable, not a regular file, larger than ``limit`` (the message states
        the limit and the size), or not ``encoding`` text.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | _CLOEXEC)
    except OSError as exc:
        raise ScenarioError(field, f"cannot read {_shown(p)}: {exc.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ScenarioError(field, f"expected a regular {what}, got {_shown(p)}")
        too_big = (f"expected a {what} of at most {_size(limit)} (fodesign's input limit), "
                   f"got {_shown(p)} of")  # fmt: skip
        if st.st_size > limit:
            raise ScenarioError(field, f"{too_big} {_size(st.st_size)}")
        chunks, got = [], 0
        while got <= limit:  # the file may grow while it is read: never more than limit + 1
            chunk = os.read(fd, min(1 << 20, limit + 1 - got))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
        if got > limit:
            raise ScenarioError(field, f"{too_big} more than {_size(limit)}")
    except OSError as exc:
        raise ScenarioError(field, f"cannot read {_shown(p)}: {exc.strerror}") from None
    finally:
        os.close(fd)
    _INPUTS.add(_key(st))
    try:
        return b"".join(chunks).decode(encoding)
    except UnicodeDecodeError as exc:
        raise ScenarioError(field, f"expected {encoding} text, got {_shown(p)} "
                                   f"({exc.reason} at byte {exc.start})") from None  # fmt: skip


def is_user_input(path: str | Path) -> bool:
    """Whether ``path`` is (still) a file this process read with :func:`read_input`."""
    try:
        return _key(os.stat(path)) in _INPUTS
    except OSError:
        return False


# ----------------------------------------------------------------------------- checks
def _root_of(path: Path) -> tuple[Path, str] | None:
    """The innermost output root that lexically contains the absolute ``path``."""
    best: tuple[Path, str] | None = None
    for root, option in _ROOTS.items():
        if (path == root or root in path.parents) and (
            best is None or len(root.parts) > len(best[0].parts)
        ):
            best = (root, option)
    return best


def _leaf_problem(st: os.stat_result | None, where: Path, root: Path | None) -> str | None:
    """Why a file may not be written at ``where`` (``st``: its lstat, None if absent)."""
    if st is None:
        return None
    if stat.S_ISLNK(st.st_mode) and root is None:
        return None  # a file the user named (--json FILE): the rename replaces the link itself
    inside = "" if root is None else f" (fodesign writes only inside {_shown(root)})"
    if stat.S_ISLNK(st.st_mode):
        try:
            to = f" to {_shown(os.readlink(where), 60)}"
        except OSError:
            to = ""
        return f"expected a file or nothing at {_shown(where)}, got a symbolic link{to}{inside}"
    if stat.S_ISDIR(st.st_mode):
        return f"expected a file or nothing at {_shown(where)}, got a folder"
    if not stat.S_ISREG(st.st_mode):
        return f"expected a file or nothing at {_shown(where)}, got a special file"
    if _key(st) in _INPUTS:
        return (f"expected an output path, got {_shown(where)}, a file given as input "
                "(fodesign never overwrites its inputs)")  # fmt: skip
    return None


def _dir_problem(st: os.stat_result | None, where: Path, root: Path) -> str | None:
    """Why ``where`` cannot be a folder of outputs (``st``: its lstat, None if absent)."""
    if st is None or stat.S_ISDIR(st.st_mode):
        return None
    if stat.S_ISLNK(st.st_mode):
        try:
            to = f" to {_shown(os.readlink(where), 60)}"
        except OSError:
            to = ""
        return (f"expected a folder or nothing at {_shown(where)}, got a symbolic link{to} "
                f"(fodesign writes only inside {_shown(root)})")  # fmt: skip
    return f"expected a folder or nothing at {_shown(where)}, got a file"


def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None


def _check_names(root: Path, option: str, files: Iterable[str], dirs: Iterable[str]) -> None:
    """Refuse (before any work) a name below ``root`` that cannot take its output.

    ``dirs``: folders (each component must be a real folder or absent); ``files``: files, whose
    last component may be a glob pattern (``figures/*.png``: every existing match is checked).
    """

    def chain(parts: tuple[str, ...]) -> Path | None:
        """The folder ``root/parts`` when every component exists as a real folder."""
        where = root
        for part in parts:
            where = where / part
            st = _lstat(where)
            problem = _dir_problem(st, where, root)
            if problem:
                raise OutputPathError(option, problem)
            if st is None:
                return None
        return where

    for d in dirs:
        chain(Path(d).parts)
    for f in files:
        parts = Path(f).parts
        parent = chain(parts[:-1])
        if parent is None:
            continue
        leaf = parts[-1]
        if any(c in leaf for c in "*?["):
            try:
                names = sorted(n for n in os.listdir(parent) if fnmatch.fnmatchcase(n, leaf))
            except OSError:
                names = []
        else:
            names = [leaf]
        for n in names:
            problem = _leaf_problem(_lstat(parent / n), parent / n, root)
            if problem:
                raise OutputPathError(option, problem)


def _probe_dir(path: Path, option: str, given: Path) -> None:
    try:
        fd, tmp = tempfile.mkstemp(dir=path, prefix=".fodesign-probe.")
    except OSError as exc:
        where = "" if path == given else f"; {str(path)!r} cannot be written"
        raise OutputPathError(
            option, f"expected a writable path, got {str(given)!r} ({exc.strerror}{where})"
        ) from None
    os.close(fd)
    os.unlink(tmp)


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def _usable(path: Path, option: str) -> None:
    problem = path_problem(path)
    if problem is not None:
        raise OutputPathError(
            option, f"expected a writable path, got {shown_path(path)} ({problem})"
        )


def check_output_dir(path: str | Path, option: str = "--out", *, files: Iterable[str] = (),
                     dirs: Iterable[str] = ()) -> Path:  # fmt: skip
    """Fail fast unless ``path`` is, or can be created as, a writable directory.

    Creates nothing: the nearest existing ancestor must be a writable directory. ``path``
    becomes an output root (module docstring): no write below it follows a symbolic link.
    ``files`` and ``dirs`` are the names (relative to ``path``; a file's last component may be
    a glob pattern) the command will write: each must be absent or of its kind, not a link.
    """
    path = Path(path)
    _usable(path, option)
    if path.exists() and not path.is_dir():
        raise OutputPathError(option, f"expected a directory, got the file {str(path)!r}")
    base = _nearest_existing(path)
    if not base.is_dir():
        raise OutputPathError(
            option, f"expected a directory, got {str(path)!r} ({str(base)!r} is a file)"
        )
    _probe_dir(base, option, path)
    if path.is_dir():
        _check_names(path, option, files, dirs)
    _ROOTS[Path(os.path.abspath(path))] = option
    return path


def check_output_file(path: str | Path, option: str) -> Path:
    """Fail fast unless ``path`` can be written as a regular file."""
    path = Path(path)
    _usable(path, option)
    if path.is_dir():
        raise OutputPathError(option, f"expected a file path, got the directory {str(path)!r}")
    if path.exists() and not os.access(path, os.W_OK):
        raise OutputPathError(option, f"expected a writable file, got {str(path)!r}")
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise OutputPathError(
            option, f"expected a file in a directory, got {str(path)!r} ({str(base)!r} is a file)"
        )
    _probe_dir(base, option, path)
    _FILES[Path(os.path.abspath(path))] = option  # a refusal at write time names the option
    return path


# ----------------------------------------------------------------------------- writing
def _open_dir(root: Path, parts: tuple[str, ...], option: str) -> int:
    """A descriptor of the folder ``root/parts``, created as needed, never through a link."""
    root.mkdir(parents=True, exist_ok=True)
    fd = os.open(root, _DIR)
    try:
        where = root
        for part in parts:
            where = where / part
            try:
                nxt = os.open(part, _DIR | _NOFOLLOW, dir_fd=fd)
            except FileNotFoundError:
                with contextlib.suppress(FileExistsError):
                    os.mkdir(part, 0o777, dir_fd=fd)
                nxt = os.open(part, _DIR | _NOFOLLOW, dir_fd=fd)
            except OSError:  # ELOOP (a link) or ENOTDIR (a file): say which
                st = os.stat(part, dir_fd=fd, follow_symlinks=False)
                why = _dir_problem(st, where, root) or f"cannot open the folder {_shown(where)}"
                raise OutputPathError(option, why) from None
            os.close(fd)
            fd = nxt
        return fd
    except BaseException:
        os.close(fd)
        raise


def _leaf_at(fd: int, name: str, where: Path, root: Path | None, option: str) -> None:
    try:
        st = os.stat(name, dir_fd=fd, follow_symlinks=False)
    except FileNotFoundError:
        return
    problem = _leaf_problem(st, where, root)
    if problem:
        raise OutputPathError(option, problem)


def _place(fd: int, name: str, data: bytes, mode: int) -> None:
    """``data`` as ``name`` in the folder ``fd``: a new file (O_EXCL, O_NOFOLLOW), renamed."""
    tmp = f".{name[:200]}.{secrets.token_hex(4)}.tmp"
    wfd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC, 0o600,
                  dir_fd=fd)  # fmt: skip
    try:
        with os.fdopen(wfd, "wb") as fh:
            fh.write(data)
            os.fchmod(fh.fileno(), mode)  # 0600 at creation; these are documents to share
        os.replace(tmp, name, src_dir_fd=fd, dst_dir_fd=fd)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp, dir_fd=fd)
        raise


def write_bytes(path: str | Path, data: bytes, *, mode: int = 0o644) -> Path:
    """Write ``data`` to ``path`` atomically (a new file in its folder, then a rename).

    Below an output root no component is followed through a symbolic link, and nothing replaces
    a link, a folder or a file read as input (:class:`OutputPathError` on the root's option).
    """
    path = Path(path)
    absolute = Path(os.path.abspath(path))
    found = _root_of(absolute)
    if found is None:
        root, option = None, _FILES.get(absolute, "output")
        absolute.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(absolute.parent, _DIR)
    else:
        root, option = found
        rel = absolute.relative_to(root).parts
        if not rel:
            raise OutputPathError(option, f"expected a file inside {_shown(root)}, got the "
                                          "folder itself")  # fmt: skip
        fd = _open_dir(root, rel[:-1], option)
    try:
        _leaf_at(fd, absolute.name, absolute, root, option)
        _place(fd, absolute.name, data, mode)
    finally:
        os.close(fd)
    return path


def write_text(path: str | Path, text: str, *, mode: int = 0o644) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"), mode=mode)


def write_json(path: str | Path, data: object) -> Path:
    """Write ``data`` as indented JSON (no NaN/inf: they are not JSON) atomically."""
    return write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def _install(stage: Path, target: Path, option: str) -> None:
    """Move the files of ``stage`` into ``target``, after checking every destination name."""
    files, dirs = [], []
    for src in sorted(stage.rglob("*")):
        (dirs if src.is_dir() else files).append(src.relative_to(stage))
    root = Path(os.path.abspath(target))
    _ROOTS.setdefault(root, option)
    if target.is_dir():  # every name first: a bad one leaves target as it was
        _check_names(target, option, [str(f) for f in files], [str(d) for d in dirs])
    for d in dirs:
        os.close(_open_dir(root, d.parts, option))
    for f in files:
        fd = _open_dir(root, f.parts[:-1], option)
        try:
            _leaf_at(fd, f.name, root / f, root, option)
            os.replace(stage / f, f.name, dst_dir_fd=fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def staged_directory(target: str | Path, option: str = "--out") -> Iterator[Path]:
    """Yield a temporary sibling of ``target`` to fill; on success move its files into ``target``.

    On any exception (including Ctrl-C) the temporary folder is removed and ``target`` is left
    as it was. Existing files in ``target`` with the same names are replaced, others are kept;
    every destination name is checked before the first file moves (a folder, a link or an input
    where a file goes: :class:`OutputPathError` on ``option``, and ``target`` is left as it was).
    """
    target = Path(target)
    if target.is_dir():  # stage inside: no byte outside target, even for a moment
        tmp = Path(tempfile.mkdtemp(dir=target, prefix=".fodesign-stage."))
    else:  # a new target: staged beside it, so a failure leaves no empty folder
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}."))
    try:
        yield tmp
        _install(tmp, target, option)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
