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
import shutil
import subprocess
import sys
import tempfile

import pandas as pd

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
# the scenario file of tutorial 2, shared by the tutorials (from the repository root or here)
ring3 = next(p for p in (pathlib.Path("docs/tutorials/ring3.yaml"), pathlib.Path("ring3.yaml"))
             if p.is_file())  # fmt: skip
shutil.copy(ring3, work / "ring3.yaml")  # the campaign names it relative to itself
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
