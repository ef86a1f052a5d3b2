# %% [markdown]
# # 3. A robustness campaign with `fodesign sweep`
#
# One run says little about robustness. A campaign ([format](../reference/campaign-format.md))
# runs many variants of a base scenario on Dask: Monte Carlo draws over dotted scenario paths,
# optionally crossed with a grid. This one perturbs the `ring3` scenario of
# [tutorial 2](t2_own_scenario.py): random follower starts, a random fault onset and loss of
# effectiveness on F1, for two adaptation rates. It is kept tiny (8 cases of 2 s, one worker)
# so the page builds fast; the built-in `robustness` campaign is the full-size one.

# %%
import pathlib
import subprocess
import sys
import tempfile

import pandas as pd

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
(work / "ring3.yaml").write_text("""\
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
(work / "campaign.yaml").write_text("""\
name: ring3-robustness
description: ring3, 2 s, random starts and fault on F1, two adaptation rates.
base: ring3.yaml           # relative to this file
t_end: 2
faults: true
seed: 7
cases: 4                   # Monte Carlo draws per grid cell
vary:
  followers.*.initial: {uniform: [-4, 4]}
  followers.0.faults.0.start: {uniform: [0.5, 1.0]}
  followers.0.faults.0.effectiveness: {uniform: [0.3, 1.0]}
grid:
  controller.gamma[3-8]: [20, 100]
summary: {metric: rmse, worst: 3}  # 2 s end before the 5 s transient: after it is undefined
""")

# %% [markdown]
# Run it from the shell (a `LocalCluster` of one worker process; `--scheduler ADDRESS` sends
# it to an existing cluster instead). Every finished case is stored at once under
# `out/results/`, so a rerun on the same folder computes only the missing ones.

# %%
out = work / "out"
cmd = [
    sys.executable,
    "-m",
    "fodesign.cli",
    "sweep",
    str(work / "campaign.yaml"),
    "--out",
    str(out),
    "--workers",
    "1",
    "-q",
]
run = subprocess.run(cmd, capture_output=True, text=True)
print(run.stdout.strip())
print(run.stderr.strip()[-2000:])
assert run.returncode == 0
print(sorted(p.name for p in out.iterdir()))

# %% [markdown]
# ## Reading `results.parquet`
#
# One row per case: its index, grid cell and drawn values, the status (`ok` or `blowup`) and
# the metrics of `fodesign.metrics.trajectory_metrics`.

# %%
df = pd.read_parquet(out / "results.parquet")
print(df.shape)
print(list(df.columns))
assert len(df) == 8  # 4 draws x 2 grid cells

# %%
grid_col = [c for c in df.columns if "gamma" in c][0]
# a 2 s run ends before the 5 s transient, so the after-transient metrics are undefined (NaN)
assert df["rmse_after_transient"].isna().all()
table = df.groupby(grid_col)[["rmse", "final_error", "max_abs_u"]].agg(["median", "max"])
table  # noqa: B018 (the cell's value is shown)

# %%
assert df["status"].eq("ok").all()
print(
    "worst case:",
    df.loc[df["rmse"].idxmax(), ["case", grid_col, "rmse"]].to_dict(),
)

# %% [markdown]
# `summary.html` / `summary.md` in the same folder show the campaign at a glance (a map of the
# summary metric over the grid and the worst cases):

# %%
print((out / "summary.md").read_text()[:1500])
