"""``fodesign sweep``: a robustness campaign on Dask (part of the composition root,
:mod:`fodesign.cli`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from fodesign.errors import (
    EXIT_OK,
)


def cmd_sweep(args: argparse.Namespace) -> int:
    from fodesign.sweep import load_campaign, run

    # validate the campaign and the folder before any cluster starts
    campaign = load_campaign(args.campaign)
    df = run(campaign, out=args.out, scheduler=args.scheduler, workers=args.workers,
             max_cases=args.max_cases, progress=not args.quiet,
             worker_timeout=args.worker_timeout)  # fmt: skip
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    print(f"sweep {campaign.name}: {len(df)} cases (" + ", ".join(
        f"{counts.get(s, 0)} {s}" for s in ("ok", "blowup", "error"))
        + f"); wrote {Path(args.out) / 'results.parquet'} and summary.html")  # fmt: skip
    return EXIT_OK


def add_sweep(sub) -> None:
    """The ``fodesign sweep`` subcommand."""
    w = sub.add_parser("sweep", help="robustness campaign on Dask: results.parquet, summary",
                       description="Run a campaign (Monte Carlo draws and grids over dotted "
                       "scenario paths) on a Dask LocalCluster or an existing cluster; each "
                       "finished case is kept in DIR/results/, a rerun computes only the "
                       "missing ones; writes results.parquet, campaign.yaml, run.json and "
                       "summary.html/md.")  # fmt: skip
    w.add_argument("campaign", help="built-in campaign name (an unknown name lists them, e.g. "
                                    "robustness) or a campaign YAML file")  # fmt: skip
    w.add_argument(
        "--out",
        metavar="DIR",
        required=True,
        help="results folder (rerunning on it computes only the missing cases)",
    )
    w.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a "
                        "LocalCluster)")  # fmt: skip
    w.add_argument("--worker-timeout", type=float, default=60.0, metavar="SECONDS",
                   help="with --scheduler: wait this long for its first worker, then exit 2 "
                        "(default 60)")  # fmt: skip
    w.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="LocalCluster processes, one thread each (default: cores; at most 4 x cores)",
    )
    w.add_argument("--max-cases", type=int, metavar="N", help="only the first N cases")
    w.add_argument("-q", "--quiet", action="store_true", help="no progress bar on stderr")
