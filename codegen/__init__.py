"""CasADi → C for the per-agent controller (eqs. (6)-(7), (9), (15)-(17)).

- :mod:`~codegen.generate`: C sources per follower, every symbol prefixed, cached by hash;
- :mod:`~codegen.build`: the system C compiler (``-Wall -Wextra -Werror -pedantic``);
- :mod:`~codegen.compiled`: :class:`CompiledController`, the ctypes-loaded library with the
  symbolic controller's call signature (software in the loop);
- :mod:`~codegen.soe`: the bounded-memory fractional integrator's size checks and Python mirrors,
  on the sum-of-exponentials kernel of :mod:`fodesign.fde.soe`;
- :mod:`~codegen.embedded`: the standalone embedded C package (``fodesign codegen``);
- :mod:`~codegen.fmu`: that package's step layer as one FMI 2.0 Co-Simulation FMU per follower
  (``fodesign codegen --fmu``);
- :mod:`~codegen.cosim`: :class:`FmuController`, those FMUs (loaded with FMPy) as the
  simulator's per-follower controllers (software in the loop through FMI).

:func:`compile_controllers` gives one compiled controller per follower, for the composition
roots (CLI, report) to pass to ``fodesign.simulate(scenario, controller=...)``; the simulator
never imports codegen. Generated sources and libraries are cached in ``$FODESIGN_CACHE_DIR``,
else in the platform's user cache directory (``platformdirs.user_cache_dir("fodesign")``);
an unwritable one is an :class:`fodesign.errors.OutputPathError` naming the variable.
Importing codegen loads CasADi, numpy and scipy, fodesign's scenario and symbolic layers, the
fractional solver :mod:`fodesign.fde` (for the kernel) and the foundation modules -- not the
simulator, the report or matplotlib.
"""

from codegen.build import compile_library, find_compiler
from codegen.compiled import CompiledController, compile_controller, compile_controllers
from codegen.cosim import FmuController, fmu_controllers
from codegen.embedded import EmbeddedPackage, estimate_embedded, write_embedded
from codegen.errors import CodegenError, CompileError, CompilerNotFoundError
from codegen.generate import (
    ControllerSizes,
    GeneratedController,
    generate_controller,
    symbol_prefix,
)
from codegen.soe import SoeKernel, soe_kernel, stability_limit

__all__ = [
    "CodegenError", "CompileError", "CompiledController", "CompilerNotFoundError",
    "ControllerSizes", "EmbeddedPackage", "FmuController", "GeneratedController", "SoeKernel",
    "compile_controller", "compile_controllers", "compile_library", "estimate_embedded",
    "find_compiler", "fmu_controllers", "generate_controller", "soe_kernel", "stability_limit",
    "symbol_prefix", "write_embedded",
]  # fmt: skip
