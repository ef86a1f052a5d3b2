"""Exceptions of the code generator (built-in subclasses, messages "expected X, got Y")."""

from __future__ import annotations


class CodegenError(RuntimeError):
    """Generation, compilation or loading of C code failed."""


class CompilerNotFoundError(CodegenError, FileNotFoundError):
    """No C compiler: neither the ``cc`` argument, ``$CC`` nor ``cc`` on ``PATH``."""


class CompileError(CodegenError):
    """The C compiler rejected a source; ``stderr`` holds its diagnostics."""

    def __init__(self, command: list[str], stderr: str) -> None:
        self.command = list(command)
        self.stderr = stderr
        super().__init__(f"C compiler failed: {' '.join(command)}\n{stderr.strip()}")
