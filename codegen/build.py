"""The system C compiler, strict flags (``-Wall -Wextra -Werror -pedantic``).

The implementation is the foundation module :mod:`fodesign.compiler` (the fractional solver's
compiled time loop uses it too); this module keeps codegen's public names.
"""

from fodesign.compiler import (
    LIBS,
    SHARED_FLAGS,
    STRICT_CFLAGS,
    build_key,
    compile_library,
    compiler_identity,
    find_compiler,
)

__all__ = [
    "LIBS", "SHARED_FLAGS", "STRICT_CFLAGS", "build_key", "compile_library",
    "compiler_identity", "find_compiler",
]  # fmt: skip
