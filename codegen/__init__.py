"""CasADi → C for the per-agent controller (eqs. (6)-(7), (9), (15)-(17)).

- :mod:`~codegen.generate`: C sources per follower, every symbol prefixed, cached by hash;
- :mod:`~codegen.build`: the system C compiler (``-Wall -Wextra -Werror -pedantic``);
- :mod:`~codegen.compiled`: :class:`CompiledController`, the ctypes-loaded library with the
  symbolic controller's call signature (software in the loop);
- :mod:`~codegen.soe`: sum-of-exponentials kernel of the bounded-memory fractional integrator;
- :mod:`~codegen.embedded`: the standalone embedded C package (``fodesign codegen``).
"""

from codegen.build import compile_library, find_compiler
from codegen.compiled import CompiledController, compile_controller, compile_controllers
from codegen.embedded import EmbeddedPackage, write_embedded
from codegen.errors import CodegenError, CompileError, CompilerNotFoundError
from codegen.generate import (
    ControllerSizes,
    GeneratedController,
    generate_controller,
    symbol_prefix,
)
from codegen.soe import SoeKernel, soe_kernel

__all__ = [
    "CodegenError", "CompileError", "CompiledController", "CompilerNotFoundError",
    "ControllerSizes", "EmbeddedPackage", "GeneratedController", "SoeKernel", "compile_controller",
    "compile_controllers", "compile_library", "find_compiler", "generate_controller",
    "soe_kernel", "symbol_prefix", "write_embedded",
]  # fmt: skip
