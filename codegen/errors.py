"""Exceptions of the code generator (built-in subclasses, messages "expected X, got Y").

Defined in :mod:`fodesign.compiler` (shared with the fractional solver's compiled loop).
"""

from fodesign.compiler import CodegenError, CompileError, CompilerNotFoundError

__all__ = ["CodegenError", "CompileError", "CompilerNotFoundError"]
