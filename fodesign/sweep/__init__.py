"""Robustness campaigns on Dask (``fodesign sweep``): Monte Carlo draws and parameter maps.

A campaign (:mod:`~fodesign.sweep.spec`) is a base scenario, distributions and grids over
dotted scenario paths; each case (:mod:`~fodesign.sweep.draw`) takes its numbers from
``SeedSequence(seed).spawn`` by index, runs on a Dask cluster (:mod:`~fodesign.sweep.runner`,
:mod:`~fodesign.sweep.worker`), is persisted the moment it returns
(:mod:`~fodesign.sweep.store`), and the campaign is summarised in ``summary.html``/``.md``
(:mod:`~fodesign.sweep.summary`). Python API::

    import fodesign.sweep
    df = fodesign.sweep.run("robustness", out="out/robustness")   # a pandas DataFrame
    rows = fodesign.sweep.run_variants(camp, [{"controller.sign_k": k} for k in (10, 20)])
"""

from fodesign.sweep.job import CaseJob
from fodesign.sweep.run_options import RunOptions
from fodesign.sweep.runner import (
    close_client,
    dask_client,
    jobs,
    run,
    run_variants,
    scheduler_client,
)
from fodesign.sweep.spec import Campaign, campaign_from_data, list_campaigns, load_campaign
from fodesign.sweep.worker import run_case

__all__ = [
    "close_client",
    "scheduler_client",
    "dask_client",
    "Campaign", "CaseJob", "RunOptions", "campaign_from_data", "jobs", "list_campaigns",
    "load_campaign", "run", "run_case", "run_variants",
]  # fmt: skip
