"""The system C compiler and the cache directory of compiled artefacts (foundation).

Used by :mod:`codegen` (the controllers) and by :mod:`fodesign.fde` (the compiled time loop),
so it lives below both. The flags are strict on purpose: the generated sources (after
:func:`silence_unused_parameters`) compile without a single warning under
gcc and clang with ``-Wall -Wextra -Werror -pedantic``, and the tests keep it that way.

**Cache directory.** ``$FODESIGN_CACHE_DIR`` if set, else the platform's user cache directory
(``platformdirs.user_cache_dir("fodesign")``, e.g. ``~/.cache/fodesign`` on Linux); one that
cannot be created or written is an :class:`fodesign.errors.OutputPathError` naming the
variable.

**Verified loads** (issue 25, class 12). :func:`compile_library` records the SHA-256 of every
library it writes beside it (``<library>.sha256``); a cache loads a library only when
:func:`verified_library` says its bytes still have that hash, and rebuilds it otherwise (a
foreign ELF, an empty or a random file, a build of another version), so a damaged cache
repairs itself instead of failing in ``dlopen``.
"""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from fodesign.atomic import check_output_dir, write_bytes, write_text
from fodesign.errors import FodesignError, OutputPathError, ScenarioError, echo

#: Environment variable naming the cache directory (default: the platform's user cache dir).
CACHE_ENV = "FODESIGN_CACHE_DIR"
#: Flags of every compilation (objects and shared libraries).
STRICT_CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-fPIC")
#: Extra flags of a shared library.
SHARED_FLAGS = ("-shared",)
#: Libraries linked last.
LIBS = ("-lm",)
#: Suffix of the file beside a library that records its SHA-256 (:func:`verified_library`).
DIGEST_SUFFIX = ".sha256"


class CodegenError(FodesignError, RuntimeError):
    """Generation, compilation or loading of C code failed; ``field`` names what (exit 2: the
    compiler or its environment is the user's, a bug in generated code is caught by tests)."""


class CompilerNotFoundError(CodegenError, FileNotFoundError):
    """No C compiler: neither the ``cc`` argument, ``$CC`` nor ``cc`` on ``PATH``."""


class CompileError(CodegenError):
    """The C compiler rejected a source; ``stderr`` holds its diagnostics."""

    def __init__(self, command: list[str], stderr: str) -> None:
        self.command = list(command)
        self.stderr = stderr
        # the first diagnostic line is the message a user sees; str() keeps all of them
        first = (stderr.strip().splitlines() or ["no diagnostics"])[0]
        super().__init__("cc", f"expected {command[0]!r} to compile the C source, got: {first}")
        self.args = (f"C compiler failed: {' '.join(command)}\n{stderr.strip()}",)


def cache_root(cache_dir: str | os.PathLike | None = None) -> Path:
    """``cache_dir``, else ``$FODESIGN_CACHE_DIR``, else ``platformdirs.user_cache_dir``.

    Only resolves the path; :func:`writable_cache` checks it.
    """
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    import platformdirs  # only when no directory is given

    return Path(platformdirs.user_cache_dir("fodesign"))


def writable_cache(cache_dir: str | os.PathLike | None = None) -> Path:
    """:func:`cache_root`, created if missing, after checking it can be written.

    Raises
    ------
    fodesign.errors.OutputPathError
        One line naming ``FODESIGN_CACHE_DIR`` (how to choose another directory).
    """
    root = cache_root(cache_dir)
    try:
        check_output_dir(root, CACHE_ENV)
        root.mkdir(parents=True, exist_ok=True)
    except OutputPathError as exc:
        raise OutputPathError(
            CACHE_ENV, f"{exc.message}; set {CACHE_ENV} to a writable directory"
        ) from None
    except OSError as exc:
        raise OutputPathError(
            CACHE_ENV,
            f"expected a writable cache directory, got {str(root)!r} "
            f"({exc.strerror}); set {CACHE_ENV} to a writable directory",
        ) from None
    return root


def find_compiler(cc: str | None = None) -> list[str]:
    """The C compiler command: ``cc`` if given, else ``$CC``, else ``cc`` on ``PATH``.

    Returns the command as a list (``$CC`` may carry arguments, e.g. ``"ccache gcc"``).

    Raises
    ------
    CompilerNotFoundError
        When the program is not found.
    fodesign.errors.ScenarioError
        ``CC`` (or ``cc``) that is not shell syntax (an unclosed quote): exit 2 naming it.
    """
    spec = cc if cc is not None else os.environ.get("CC") or "cc"
    try:
        cmd = shlex.split(spec)
    except ValueError as exc:  # CC="gcc '": bad input, not a missing compiler
        field = "cc" if cc is not None else "CC"
        raise ScenarioError(field, f"expected a compiler command in shell syntax, got "
                                   f"{echo(spec)} ({exc})") from None  # fmt: skip
    if not cmd or shutil.which(cmd[0]) is None:
        raise CompilerNotFoundError(
            "cc", f"expected a C compiler on PATH (argument, $CC or 'cc'), got {spec!r}"
        )
    return cmd


def compiler_identity(cmd: Sequence[str]) -> str:
    """First line of ``cc --version`` (part of the cache key of compiled artefacts)."""
    try:
        out = subprocess.run(
            [*cmd, "--version"], capture_output=True, text=True, timeout=60, check=False
        ).stdout
    except OSError as exc:  # pragma: no cover - find_compiler found it
        raise CompilerNotFoundError("cc", f"cannot run {cmd!r}: {exc}") from None
    return out.splitlines()[0] if out else " ".join(cmd)


def build_key(cmd: Sequence[str], flags: Sequence[str]) -> str:
    """Short hash of the compiler identity and flags."""
    text = "\n".join([compiler_identity(cmd), *cmd, *flags])
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def _run_compiler(args: list[str]) -> None:
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    if proc.returncode != 0 or proc.stderr.strip():
        raise CompileError(args, proc.stderr or f"exit code {proc.returncode}")


def compile_object(
    source: str | os.PathLike,
    output: str | os.PathLike,
    *,
    cc: str | None = None,
    cflags: Sequence[str] = STRICT_CFLAGS,
    include_dirs: Sequence[str | os.PathLike] = (),
) -> Path:
    """Compile one C file into the object ``output`` (``-c``), to link with
    :func:`compile_library`: so one library's files can take different flags.

    Raises
    ------
    CompileError
        With the compiler's diagnostics when it fails (any warning fails: ``-Werror``).
    """
    cmd = find_compiler(cc)
    _run_compiler([*cmd, *cflags, *(f"-I{d}" for d in include_dirs), "-c", str(source), "-o",
                   str(output)])  # fmt: skip
    return Path(output)


def compile_library(
    sources: Sequence[str | os.PathLike],
    output: str | os.PathLike,
    *,
    cc: str | None = None,
    cflags: Sequence[str] = STRICT_CFLAGS,
    include_dirs: Sequence[str | os.PathLike] = (),
) -> Path:
    """Compile ``sources`` into the shared library ``output`` (written atomically).

    Parameters
    ----------
    sources : paths of C files (or objects from :func:`compile_object`)
    output : path of the ``.so``
    cc : str, optional
        Compiler command (see :func:`find_compiler`).
    cflags : flags
        Default :data:`STRICT_CFLAGS`; ``-shared`` and ``-lm`` are added.
    include_dirs : directories passed as ``-I``

    Returns
    -------
    Path
        ``output``. The library is built in a temporary directory and written with
        :func:`fodesign.atomic.write_bytes` (a new file renamed over the old), so a process
        that has the old file mapped keeps a valid mapping and a failed build leaves nothing.

    Raises
    ------
    CompileError
        With the compiler's diagnostics when it fails (any warning fails: ``-Werror``).
    """
    cmd = find_compiler(cc)
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=output.parent, prefix=f".{output.name}.") as tmp:
        built = Path(tmp) / output.name
        args = [
            *cmd, *cflags, *SHARED_FLAGS, *(f"-I{d}" for d in include_dirs),
            *(str(s) for s in sources), "-o", str(built), *LIBS,
        ]  # fmt: skip
        _run_compiler(args)
        data = built.read_bytes()
        write_bytes(output, data, mode=0o755)
        # after the library: a reader between the two renames sees a mismatch and rebuilds
        write_text(digest_path(output), hashlib.sha256(data).hexdigest() + "\n")
    return output


_DEFINITION = re.compile(r"^(?P<head>[A-Za-z_][\w \*]*\b\w+\((?P<params>[^()]*)\)) ?\{$", re.M)


def silence_unused_parameters(text: str) -> str:
    """Add ``(void)p;`` for each parameter a multi-line function definition never uses.

    CasADi's entry points keep the uniform ``(arg, res, iw, w, mem)`` signature whether or not
    they use each argument, which ``-Wall -Wextra -Werror`` rejects as unused parameters. The
    casts change no behaviour and keep the sources warning-free without pragmas or dropped flags.
    """
    out, pos = [], 0
    for m in _DEFINITION.finditer(text):
        end = text.find("\n}", m.end())
        body = text[m.end() : end if end >= 0 else len(text)]
        params = m.group("params").strip()
        names = [] if params in ("", "void") else [re.findall(r"\w+", p)[-1] for p in
                                                   params.split(",")]  # fmt: skip
        unused = [n for n in names if not re.search(rf"\b{n}\b", body)]
        out.append(text[pos : m.end()])
        if unused:
            out.append("\n  " + " ".join(f"(void){n};" for n in unused))
        pos = m.end()
    out.append(text[pos:])
    return "".join(out)


def digest_path(library: str | os.PathLike) -> Path:
    """The file beside ``library`` that records its SHA-256 (``<library>.sha256``)."""
    p = Path(library)
    return p.with_name(p.name + DIGEST_SUFFIX)


def verified_library(library: str | os.PathLike) -> bool:
    """Whether ``library`` is a regular file whose SHA-256 is the one :func:`compile_library`
    recorded when it built it (False for a missing, replaced, truncated or unrecorded one:
    the caller rebuilds it)."""
    p = Path(library)
    try:
        if p.is_symlink() or not p.is_file():
            return False
        want = digest_path(p).read_text(encoding="ascii").strip()
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except (OSError, UnicodeDecodeError):
        return False
    return h.hexdigest() == want
