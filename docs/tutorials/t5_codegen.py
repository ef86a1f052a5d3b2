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
import subprocess
import sys
import tempfile

import numpy as np

import codegen
import fodesign

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
scenario_file = work / "ring3.yaml"
scenario_file.write_text("""\
name: ring3
description: Three followers on a directed ring, two constant leaders.
n_state: 2
order: 0.9
leaders:
  - {name: L1, dynamics: ["0", "0"], initial: [1.0, 1.0]}
  - {name: L2, dynamics: ["0", "0"], initial: [-1.0, 0.5]}
followers:
  - name: F1
    A: [[-1, 0.5], [0, -2]]
    g_delayed: ["sin(s1)", "0"]
    delay: "0.1"
    g_distributed: ["0", "tanh(s2)"]
    window: "0.2"
    initial: [3.0, -2.0]
    faults: [{start: 1.0, end: 1.5, effectiveness: 0.6, bias: 0.1}]
  - name: F2
    A: [[-1, 0.5], [0, -2]]
    g_delayed: ["0", "cos(s2)"]
    delay: "0.1"
    g_distributed: ["0", "0"]
    window: "0.2"
    initial: [-2.0, 2.0]
  - name: F3
    A: [[-1.5, 0], [0.3, -1]]
    g_delayed: ["0", "0"]
    delay: "0.05"
    g_distributed: ["sin(s1)", "0"]
    window: "0.1"
    initial: [0.0, 4.0]
topology:
  edges:
    - {source: L1, target: F1}
    - {source: F1, target: F2}
    - {source: F2, target: F3}
    - {source: F3, target: F1}
    - {source: L2, target: F3}
simulation: {t_end: 3, step: 0.002}
fuzzy:
  sets:
    - - {center: -1, lower_spread: 2, upper_spread: 3}
      - {center: 1, lower_spread: 2, upper_spread: 3}
    - - {center: -1, lower_spread: 2, upper_spread: 3}
      - {center: 1, lower_spread: 2, upper_spread: 3}
controller:
  gamma1: 1
  gamma2: 1
  gamma3: 50
  gamma4: 50
  gamma5: 50
  gamma6: 50
  gamma7: 50
  gamma8: 50
""")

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
