# %% [markdown]
# # The Python API in five calls
#
# Everything the command line does is a Python call on typed, immutable values. The five a
# notebook needs: **load** a scenario, **check** it, **simulate** it, compute its **metrics**,
# **plot** it; then **sweep** and **tune** for campaigns. Each cell below runs when this site
# is built (on the `repaired` scenario, 1 s).

# %%
# Show matplotlib Figures (fodesign makes them without pyplot) as images in the page.
# %matplotlib inline

# %%
import pathlib
import tempfile

import fodesign
from fodesign.check import run_check, to_json

print(fodesign.scenario.list_scenarios())
scenario = fodesign.scenario.load("repaired")  # a built-in name or a YAML path
print(scenario.name, scenario.n_followers, "followers", scenario.n_leaders, "leaders")

# %% [markdown]
# **check**: the certificates and conditions of `fodesign check`
# ([`run_check`][fodesign.check.compute.run_check]); `to_json` is its machine form.

# %%
result = run_check(scenario)
print(
    "ok:",
    result.verdict.ok,
    "| failures:",
    len(result.verdict.failures),
    "| warnings:",
    len(result.verdict.warnings),
)
print(sorted(to_json(result))[:8])

# %% [markdown]
# **simulate** ([`simulate`][fodesign.simulation.driver.simulate]): keyword arguments
# override the scenario's `simulation` section; `controller=` takes `"symbolic"` (the
# proposed law), `"pid"`, `"type1"` or compiled C controllers.

# %%
traj = fodesign.simulate(scenario, t_end=1.0)
print(traj.t.shape, traj.y.shape, traj.controller, "blow-up:", traj.blowup)
print("containment error at t = 1 s:", traj.containment_error[-1].round(3))

# %% [markdown]
# **metrics** ([`trajectory_metrics`][fodesign.metrics.run.trajectory_metrics]): the trajectory
# records whether the run applied the faults (`traj.faults`, from `simulate(faults=...)`);
# `faults=` overrides it. The result is a frozen `RunMetrics` (attributes; `as_dict()` is the
# JSON of `metrics.json`).

# %%
m = fodesign.trajectory_metrics(traj)
{k: m.as_dict()[k] for k in ("rmse", "final_error", "max_abs_u", "control_effort")}

# %%
assert m.final_error == traj.containment_error[-1].max()

# %% [markdown]
# **plot** ([`fodesign.report.figures`](../reference/api/report.md#plots-of-a-run)): matplotlib
# Figures, no pyplot state.

# %%
fodesign.report.plot_controls(traj)

# %% [markdown]
# **save and load** a run: `traj.save(path)` writes the `trajectory.npz` that
# `fodesign simulate` writes, and `fodesign.load_trajectory` reads it back with its scenario.

# %%
path = pathlib.Path(tempfile.mkdtemp()) / "trajectory.npz"
traj.save(path)
again = fodesign.load_trajectory(path)
assert (again.y == traj.y).all() and again.scenario.name == "repaired"

# %% [markdown]
# **sweep** and **tune** run on Dask (a `LocalCluster` unless given `client=` or
# `scheduler=`):
#
# ```python
# import fodesign.sweep, fodesign.tune
# df = fodesign.sweep.run("robustness", out="out/robustness", max_cases=20)  # pandas DataFrame
# res = fodesign.tune.tune("repaired", controller="pid", budget=16)  # a TuneResult (.as_dict())
# ```
#
# Both are executed on a small scenario in [tutorial 3](t3_campaign.py) and
# [tutorial 4](t4_tune_compare.py).
