# %% [markdown]
# # 1. The paper's example: check it, simulate it, see why it escapes
#
# The built-in scenario `paper` is the example of Hu & Niazi as printed: five fractional-order
# followers, two fractional Lorenz leaders, the interval type-2 fuzzy observer-based law (9) and
# the adaptive laws (15)-(17). This tutorial audits its certificates, simulates it, and finds the
# finite-time escape that `fodesign simulate paper` reports (exit code 3).
#
# The same from a shell: `fodesign check paper` and `fodesign simulate paper`.

# %%
# Show matplotlib Figures (fodesign makes them without pyplot) as images in the page.
# %matplotlib inline

# %%
import re
import subprocess
import sys
import tempfile

import fodesign
from fodesign.check import format_check, run_check
from fodesign.report.figures import plot_follower_states

scenario = fodesign.scenario.load("paper")
print(
    scenario.name,
    "-",
    scenario.n_followers,
    "followers,",
    scenario.n_leaders,
    "leaders,",
    "order",
    scenario.followers[0].order,
    ", step",
    scenario.simulation.step,
    "s",
)

# %% [markdown]
# ## The certificates
#
# `run_check` computes what `fodesign check` prints: the topology (Assumption 1, Lemma 6), the
# Lyapunov certificate of Theorem 1 with its SDP cross-check, Lipschitz bounds, the delay
# assumptions, conditions (19) and the ideal gains (18). Its verdict lists what fails.

# %%
result = run_check(scenario)
print("\n".join(format_check(result).splitlines()[:25]))
print("...")
print("verdict ok:", result.verdict.ok)
for failure in result.verdict.failures[:6]:
    print(" -", failure)

# %%
assert not result.verdict.ok  # the paper's own constants fail some of its conditions

# %% [markdown]
# ## The simulation
#
# `fodesign.simulate` integrates the Caputo closed loop. A short horizon is enough: the run
# stops at the escape, with the partial trajectory and a `blowup` record naming the state and
# the plant term that dominated.

# %%
traj = fodesign.simulate(scenario, t_end=0.5)
print(traj.blowup.message)
print("largest right-hand-side terms at the last good step:")
for term, value in sorted(traj.blowup.terms.items(), key=lambda kv: -abs(kv[1])):
    print(f"  {term:12s} {value: .3g}")

# %% [markdown]
# The distributed-delay term `z` (the integral of `exp(s1)` over the delay window) outgrows
# everything else: once `s1` is a few tens, `exp(s1)` feeds back into the state faster than
# the controller can act. The README's "What the paper's example does" records the same escape
# with other methods and steps, so it is not a numerical artefact.
#
# The command line agrees with the Python API to the millisecond:

# %%
with tempfile.TemporaryDirectory() as tmp:
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "fodesign.cli",
            "simulate",
            "paper",
            "--t-end",
            "0.5",
            "--no-plots",
            "--out",
            tmp,
        ],
        capture_output=True,
        text=True,
    )
print("exit code", run.returncode)
print(run.stderr.strip().splitlines()[-1])
cli_t = float(re.search(r"at t = ([0-9.]+) s", run.stderr).group(1))
assert run.returncode == 3  # a detected blow-up
assert abs(cli_t - traj.blowup.t) < 1e-3
print(f"escape at t = {traj.blowup.t:.4f} s (Python API), {cli_t} s (CLI)")

# %% [markdown]
# ## What the followers do before the escape

# %%
fig = plot_follower_states(traj, 0)
fig  # noqa: B018 (the cell's value is shown)
