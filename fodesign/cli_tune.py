"""The ``fodesign tune`` subcommand: tune one controller on tuning seeds, write a tune file.

Kept beside :mod:`fodesign.cli` (which registers it) so the composition root stays one screen
per subcommand; the work is :func:`fodesign.tune.tune`.
"""

from __future__ import annotations

import argparse
import json
import sys

from fodesign.errors import EXIT_OK


def add_tune(sub) -> None:
    """The ``fodesign tune`` subcommand."""
    t = sub.add_parser(
        "tune", help="tune a controller's free parameters on tuning seeds: a tune file (JSON)",
        description="Tune the proposed controller (gamma3..gamma8 in three groups, sign_k), the "
        "PID baseline (per-axis K_p, K_i, K_d) or the type-1 fuzzy baseline (input, rate and "
        "output scaling) with bounded Nelder-Mead and restarts, on the mean over the tuning "
        "seeds of ITAE(max_i dist(s_i, Co)) + 1e-5 * effort, with a budget of simulations run "
        "on Dask. Writes gains, objective, objective_initial, objective_final, budget and "
        "tuning_seeds to the --out file. Evaluation seeds (draws >= 1000) are never used.",
    )  # fmt: skip
    t.add_argument("scenario", help="built-in scenario name or YAML path")
    t.add_argument("--controller", required=True, metavar="NAME",
                   help="pid, type1 or proposed")  # fmt: skip
    t.add_argument(
        "--budget",
        type=int,
        metavar="N",
        help="a fixed budget of simulations (= --min-budget N --max-budget N)",
    )
    t.add_argument(
        "--min-budget",
        type=int,
        metavar="N",
        help="simulations before the stopping rule may stop (default 30 candidates)",
    )
    t.add_argument(
        "--max-budget",
        type=int,
        metavar="N",
        help="simulations at most; stopping there is 'not converged' (default 150 candidates)",
    )
    t.add_argument(
        "--rtol",
        type=float,
        default=0.01,
        metavar="R",
        help="stop when the best objective improved by less than R (relative) over "
        "the last --window of the candidates (default 0.01)",
    )
    t.add_argument(
        "--window",
        type=float,
        default=0.3,
        metavar="F",
        help="fraction of the candidates the rule looks back over (default 0.3)",
    )
    t.add_argument(
        "--optimiser-seed",
        type=int,
        metavar="S",
        help="seed of the Latin hypercube (default: the protocol's)",
    )
    t.add_argument("--out", required=True, metavar="FILE.json", help="the tune file")
    t.add_argument("--tuning-seeds", type=int, default=3, metavar="K",
                   help="tuning draws 0..K-1 (default 3)")  # fmt: skip
    t.add_argument("--horizon", type=float, default=None, metavar="T",
                   help="horizon of each run [s] (default 10)")  # fmt: skip
    t.add_argument("--step", type=float, default=None, metavar="H",
                   help="solver step [s] (default 0.001)")  # fmt: skip
    t.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    t.add_argument("--worker-timeout", type=float, default=60.0, metavar="SECONDS",
                   help="with --scheduler: wait this long for its first worker, then exit 2 "
                        "(default 60)")  # fmt: skip
    t.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: cores)")  # fmt: skip
    t.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")


def _command(args: argparse.Namespace) -> str:
    """The ``fodesign tune`` command line of ``args`` (recorded in the tune file)."""
    import shlex

    parts = [args.scenario, "--controller", args.controller]
    for opt in ("budget", "min_budget", "max_budget", "optimiser_seed", "horizon", "step"):
        v = getattr(args, opt)
        if v is not None:
            parts += [f"--{opt.replace('_', '-')}", f"{v:g}"]
    parts += ["--rtol", f"{args.rtol:g}", "--window", f"{args.window:g}", "--tuning-seeds",
              str(args.tuning_seeds), "--out", str(args.out)]  # fmt: skip
    return "fodesign tune " + " ".join(shlex.quote(p) for p in parts)


def cmd_tune(args: argparse.Namespace) -> int:
    """Run ``fodesign tune``: validate everything, tune, write the file atomically."""
    from fodesign.atomic import check_output_file, write_json
    from fodesign.errors import EXIT_CONDITIONS_FAIL, FodesignError, OutputPathError
    from fodesign.options import integer, positive
    from fodesign.tune import (
        HORIZON,
        STEP,
        budget_rule,
        controller_id,
        draws_campaign,
        json_ready,
        tune,
    )

    out = check_output_file(args.out, "--out")
    ctrl = controller_id(args.controller)
    integer(args.tuning_seeds, "--tuning-seeds", lo=1, hi=999)
    rule = budget_rule(budget=args.budget, min_budget=args.min_budget,
                       max_budget=args.max_budget, n_seeds=args.tuning_seeds, rtol=args.rtol,
                       window=args.window)  # fmt: skip
    if args.optimiser_seed is not None:
        integer(args.optimiser_seed, "--optimiser-seed", lo=0)
    if args.workers is not None:
        from fodesign.sweep.runner import check_workers

        check_workers(args.workers, args.scheduler)
    horizon = positive(HORIZON if args.horizon is None else args.horizon, "--horizon")
    step = positive(STEP if args.step is None else args.step, "--step")
    from fodesign.scenario.load import scenario_text

    scenario_text(args.scenario)  # named 'scenario': the draws campaign would call it 'base'
    try:
        draws_campaign(args.scenario, controller=ctrl, t_end=horizon, step=step)  # exit 2 early
    except FodesignError as exc:  # the draws campaign's keys are the user's options here
        option = {"t_end": "--horizon", "step": "--step"}.get(exc.field)
        if option is None:
            raise
        raise type(exc)(option, exc.message) from None
    from fodesign.atomic import is_user_input

    if is_user_input(out):  # the scenario just read: refused now, not after the tuning
        msg = f"expected an output file, got {str(out)!r}, a file given as input"
        raise OutputPathError("--out", f"{msg} (fodesign never overwrites its inputs)")

    def progress(done: int, budget: int, best: float) -> None:
        if not args.quiet:
            print(f"tune {ctrl}: {done}/{budget} simulations (max), best objective {best:.6g}",
                  file=sys.stderr, flush=True)  # fmt: skip

    from fodesign.sweep import close_client, scheduler_client

    client = scheduler_client(args.scheduler, args.worker_timeout)  # None: a LocalCluster
    try:
        res = tune(args.scenario, controller=ctrl, min_budget=rule.min_budget,
                   max_budget=rule.max_budget, rtol=rule.rtol, window=rule.window,
                   tuning_seeds=args.tuning_seeds, t_end=horizon, step=step,
                   optimiser_seed=args.optimiser_seed, command=_command(args),
                   workers=args.workers, client=client, progress=progress)  # fmt: skip
    finally:
        if client is not None:
            close_client(client)
    write_json(out, json_ready(res.as_dict()))
    state = "converged" if res.converged else f"not converged ({res.stop_reason})"
    print(
        f"tune {ctrl} on {args.scenario}: objective {res.objective_initial:.6g} -> "
        f"{res.objective_final:.6g} in {res.candidates} candidates, "
        f"{res.simulations} simulations, {state}; wrote {out}"
    )
    print(json.dumps(res.variant), file=sys.stderr if args.quiet else sys.stdout)
    blown = res.blowups_on_tuning_seeds
    if blown:
        print(f"fodesign: tune {ctrl}: the best candidate (objective "
              f"{res.objective_final:.6g}) still blows up on tuning seeds "
              f"{', '.join(map(str, blown))}", file=sys.stderr)  # fmt: skip
        return EXIT_CONDITIONS_FAIL
    return EXIT_OK
