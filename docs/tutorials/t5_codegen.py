# %% [markdown]
# # 5. Generate the C controller and run it
#
# `fodesign codegen` turns the proposed per-agent law (observer (6), law (9), adaptive laws
# (15)-(17)) into standalone C: one fixed-size context per follower, no heap, a
# sum-of-exponentials fractional integrator whose error bound holds over a stated horizon, a
# `Makefile` (`-Wall -Wextra -Werror -pedantic`), an example running the scenario's graph on
# toy plants and a benchmark. The same generated code can be loaded back into the simulator
# (software in the loop) to check it against the symbolic controller.
#
# This page needs a C compiler and `make` (as the test suite's codegen tests do).

# %%
import pathlib
import shutil
import subprocess
import sys
import tempfile

import numpy as np

import codegen
import fodesign

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
# the scenario file of tutorial 2, shared by the tutorials (from the repository root or here)
ring3 = next(p for p in (pathlib.Path("docs/tutorials/ring3.yaml"), pathlib.Path("ring3.yaml"))
             if p.is_file())  # fmt: skip
scenario_file = work / "ring3.yaml"
shutil.copy(ring3, scenario_file)

# %% [markdown]
# ## The embedded package

# %%
out = work / "embedded"
run = subprocess.run(
    [sys.executable, "-m", "fodesign.cli", "codegen", str(scenario_file), "--out", str(out)],
    capture_output=True,
    text=True,
)
print(run.stdout)
assert run.returncode == 0, run.stderr
print(sorted(p.name for p in out.iterdir()))

# %%
print((out / "fod_ring3_f1_step.h").read_text()[:2500])

# %% [markdown]
# Build it and run the example (the scenario's graph closed on toy plants `ds/dt = u`):

# %%
build = subprocess.run(["make", "-C", str(out), "example"], capture_output=True, text=True)
assert build.returncode == 0, build.stderr
example = subprocess.run([str(out / "example")], capture_output=True, text=True)
print(example.stdout)
assert example.returncode == 0 and example.stdout.strip().endswith("ok")

# %% [markdown]
# ## Software in the loop
#
# `codegen.compile_controllers` compiles the same law into a shared library per follower and
# loads it with ctypes; `fodesign.simulate(scenario, controller=...)` then runs the closed loop
# with the C controllers in place of the CasADi ones (`fodesign simulate --controller c` on the
# command line). The two runs agree to rounding.

# %%
scenario = fodesign.scenario.load(scenario_file)
compiled = codegen.compile_controllers(scenario)
c_run = fodesign.simulate(scenario, controller=compiled, t_end=1.0)
symbolic_run = fodesign.simulate(scenario, t_end=1.0)
gap = np.abs(c_run.y - symbolic_run.y).max() / np.abs(symbolic_run.y).max()
print(f"C vs symbolic controller over 1 s: max relative difference {gap:.2e}")
assert gap < 1e-9

# %% [markdown]
# ## The FMU
#
# !!! note "To be written: the FMU"
#     An FMI export of the controller is being built in parallel (another branch). When it
#     lands, this section will generate the FMU from the same scenario, validate it and run it
#     against the simulation above. Until then, the C package above is the deliverable.
