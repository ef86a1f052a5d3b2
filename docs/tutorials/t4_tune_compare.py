# %% [markdown]
# # 4. Tune the baselines and compare fairly
#
# Comparing the proposed controller with a PID or a type-1 fuzzy controller whose gains were
# picked by hand says more about the hand than the controller. The fair comparison gives every
# controller the same optimiser, objective and budget on *tuning seeds*, then judges all of
# them on *held-out seeds* they were never tuned on, with paired tests
# ([protocol](../concepts.md#the-fair-comparison)). This page does it on the small `ring3`
# scenario of [tutorial 2](t2_own_scenario.py) with a tiny budget, so the numbers are
# illustrative; `fodesign report` runs the same protocol at full size.

# %%
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile

import pandas as pd

from fodesign.compare.fair import FairOptions, fair_comparison
from fodesign.tune import EVALUATION_OFFSET

work = pathlib.Path(tempfile.mkdtemp(prefix="fodesign-tutorial-"))
# the scenario file of tutorial 2, shared by the tutorials (from the repository root or here)
ring3 = next(p for p in (pathlib.Path("docs/tutorials/ring3.yaml"), pathlib.Path("ring3.yaml"))
             if p.is_file())  # fmt: skip
scenario_file = work / "ring3.yaml"
shutil.copy(ring3, scenario_file)

# %% [markdown]
# ## Tune one controller from the shell
#
# `fodesign tune` spends `--budget` simulations (candidates x tuning seeds): the scenario's own
# values, a Latin hypercube, then bounded Nelder-Mead. The tune file records the gains and the
# objective before and after.

# %%
tune_file = work / "pid.json"
run = subprocess.run(
    [
        sys.executable,
        "-m",
        "fodesign.cli",
        "tune",
        str(scenario_file),
        "--controller",
        "pid",
        "--budget",
        "8",
        "--horizon",
        "2",
        "--step",
        "0.002",
        "--workers",
        "1",
        "--out",
        str(tune_file),
        "-q",
    ],
    capture_output=True,
    text=True,
)
print(run.stdout.strip() or run.stderr.strip())
assert run.returncode == 0
tuned = json.loads(tune_file.read_text())
print(json.dumps(tuned["gains"], indent=1))
assert tuned["objective_final"] <= tuned["objective_initial"]  # the start is a candidate

# %% [markdown]
# ## The whole protocol from Python
#
# `fodesign.compare.fair.fair_comparison` tunes every controller alike, evaluates each on the
# held-out seeds and runs the ablations of the proposed law. `FairOptions` sets the budgets.

# %%
options = FairOptions(budget=6, tuning_seeds=2, evaluation_seeds=4, horizon=2.0, step=0.002)
fc = fair_comparison([str(scenario_file)], options=options, workers=1)
record = fc.to_json()  # a frozen FairComparison; to_json() is metrics.json's record
print(sorted(record))

# %%
table = pd.DataFrame(record["table"])
table[["controller", "metric", "median", "interval", "blowup_rate", "n"]]

# %% [markdown]
# Each paired test compares the proposed controller with one other on the same held-out seeds
# (Wilcoxon signed-rank; a blow-up ranks worst) and gives the matched-pairs rank-biserial
# effect. With four seeds no difference can be significant at 5 %: the point of the protocol
# is that the verdict says so instead of reporting a lucky mean.

# %%
tests = pd.DataFrame(record["tests"])
tests[["against", "metric", "p_value", "effect", "median_difference"]]

# %%
print("tuning seeds", fc.tuning_seeds, "- evaluation seeds", fc.evaluation_seeds)
# the protocol's invariant: tuned below the offset, judged at and above it
assert max(fc.tuning_seeds) < EVALUATION_OFFSET <= min(fc.evaluation_seeds)
assert set(tests["against"]) == {"pid", "type1"}
print("ablation verdict on the IT2 term:", fc.it2_verdict["ring3"].verdict)
