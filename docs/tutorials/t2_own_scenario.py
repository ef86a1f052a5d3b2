# %% [markdown]
# # 2. Your own scenario: another topology and other plants
#
# A scenario is one YAML file ([format](../scenario-format.md)). Here is one written from
# scratch (`docs/tutorials/ring3.yaml`, which tutorials 3-5 reuse): two state components,
# three followers on a directed ring with other plant matrices and delays, two constant leaders
# (so the hull is a fixed segment), a short actuator fault on F1, and the controller's
# adaptation rates (15). Keys left out take the defaults the format page lists (fuzzy `q` 0.5,
# `kappa` 1, `sign: tanh` with slope 10, ...).

# %%
# Show matplotlib Figures (fodesign makes them without pyplot) as images in the page.
# %matplotlib inline

# %%
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

import fodesign
from fodesign.check import format_check, run_check
from fodesign.errors import ScenarioError
from fodesign.report.figures import plot_containment_errors

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
# the scenario file of tutorial 2, shared by the tutorials (from the repository root or here)
ring3 = next(p for p in (pathlib.Path("docs/tutorials/ring3.yaml"), pathlib.Path("ring3.yaml"))
             if p.is_file())  # fmt: skip
scenario_file = work / "ring3.yaml"
shutil.copy(ring3, scenario_file)
print(scenario_file.read_text())
scenario = fodesign.scenario.load(scenario_file)
print(scenario.name, scenario.n_followers, "followers,", scenario.n_leaders, "leaders, edges:")
print(scenario.edges)

# %% [markdown]
# A mistake in the file is reported with the field it is in (exit code 2 on the command line):

# %%
typo = work / "typo.yaml"
typo.write_text(scenario_file.read_text().replace('window: "0.2"', 'windw: "0.2"', 1))
try:
    fodesign.scenario.load(typo)
except ScenarioError as exc:
    print("ScenarioError:", exc)

# %% [markdown]
# ## Check it
#
# Every condition holds here; the warnings say where the paper's assumptions (5) are stricter
# than what its proof uses (constant delays have zero rate).

# %%
result = run_check(scenario)
print(format_check(result).split("Conditions (19)")[0])
print("verdict ok:", result.verdict.ok)
assert result.verdict.ok

# %% [markdown]
# ## Simulate it
#
# `simulate` takes the scenario's own horizon and step (3 s at h = 2 ms) unless told otherwise.
# `trajectory_metrics` gives the per-run metrics (definitions on the
# [concepts page](../concepts.md#metrics)).

# %%
traj = fodesign.simulate(scenario)
assert traj.blowup is None
metrics = fodesign.trajectory_metrics(traj)  # the run's faults, as it recorded them
for key in ("rmse", "rmse_after_transient", "settling_time", "final_error", "max_abs_u"):
    print(f"{key:22s} {getattr(metrics, key)}")
print("final distance to the hull per follower:", traj.containment_error[-1].round(4))
assert metrics.final_error < 0.05  # the followers end inside the 0.05 band of the hull

# %%
fig = plot_containment_errors([("ring3, proposed", traj, "symbolic")], band=0.05)
fig  # noqa: B018 (the cell's value is shown)

# %% [markdown]
# ## Its report
#
# `fodesign report` puts every numerical claim of the paper next to the measurement on *this*
# scenario. `--quick` shortens every horizon and `--no-fair-comparison` skips the tuning (see
# [tutorial 4](t4_tune_compare.py)); both keep this page fast. Claims that depend on the
# paper's own numbers (its printed P, Table 2) are "not checkable" or "not reproduced" on
# another scenario, as they should be.

# %%
out = work / "report"
run = subprocess.run(
    [
        sys.executable,
        "-m",
        "fodesign.cli",
        "report",
        str(scenario_file),
        "--quick",
        "--no-fair-comparison",
        "--out",
        str(out),
        "-q",
    ],
    capture_output=True,
    text=True,
)
print(run.stdout.strip() or run.stderr.strip())
assert run.returncode in (0, 1), run.stderr
print(sorted(p.name for p in out.iterdir()))
print("\n".join((out / "report.md").read_text().splitlines()[:14]))

# %%
report = json.loads((out / "metrics.json").read_text())
print(sorted(report)[:12])
