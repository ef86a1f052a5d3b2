"""The ``fodesign report`` subcommand: options, the fair comparison (issue 13), the report.

Kept beside :mod:`fodesign.cli` (which registers it) so the composition root stays one screen
per subcommand; the work is :func:`fodesign.report.build.build_report` and
:func:`fodesign.compare.fair.fair_comparison`.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from fodesign.errors import EXIT_CONDITIONS_FAIL, EXIT_OK

if TYPE_CHECKING:  # pragma: no cover (the CLI imports no solver to parse its arguments)
    from fodesign.compare.result import FairComparison

#: What ``fodesign report`` writes into --out (:func:`fodesign.report.build.write_report`).
REPORT_FILES = ("report.md", "report.html", "metrics.json", "figures/*.png", "figures/*.svg",
                "tuned/*.json")  # fmt: skip


def cmd_report(args: argparse.Namespace) -> int:
    """Run ``fodesign report``: validate every option, then the fair comparison, the report."""
    import shlex
    import time

    from fodesign.atomic import check_output_dir
    from fodesign.options import positive_options
    from fodesign.report.build import build_report, resolve_scenarios, sweep_plan, write_report

    t0 = time.perf_counter()  # the whole command's wall time (issue 21)
    # validate every option before anything runs or is written
    positive_options(("--t-end", args.t_end), ("--scaling-horizon", args.scaling_horizon),
                     ("--worker-timeout", args.worker_timeout))  # fmt: skip
    if args.workers is not None:
        from fodesign.sweep.runner import check_workers

        check_workers(args.workers, args.scheduler)
    out = check_output_dir(args.out, "--out", files=REPORT_FILES, dirs=("figures", "tuned"))
    scenarios = resolve_scenarios(args.scenario)  # unknown name / invalid file: exit 2 now
    _check_run_sizes(args, [scenarios[0], *scenarios[1]])
    sweep_plan(args.scenario, quick=args.quick, scaling_horizon=args.scaling_horizon)
    files = _tune_files(args)  # every tune file read and its formulation hash checked: exit 2
    parts = [args.scenario, "--out", str(out)]
    parts += (["--t-end", f"{args.t_end:g}"] if args.t_end is not None else []) + (
        ["--quick"] if args.quick else []
    )
    parts += ["--no-fair-comparison"] if args.no_fair_comparison else []
    parts += ["--tuned", args.tuned] if args.tuned else []
    parts += ["--retune"] if args.retune else []
    if args.scaling_horizon is not None:
        parts += ["--scaling-horizon", f"{args.scaling_horizon:g}"]
    command = "fodesign report " + " ".join(shlex.quote(a) for a in parts)
    fair = _fair_comparison(args, files, command)
    report = build_report(args.scenario, t_end=args.t_end, quick=args.quick, command=command,
                          scaling_horizon=args.scaling_horizon, fair_comparison=fair,
                          progress=not args.quiet, command_started=t0,
                          workers=args.workers)  # fmt: skip
    write_report(report, out)
    counts: dict[str, int] = {}
    for c in report.claims:
        counts[c.verdict] = counts.get(c.verdict, 0) + 1
    comps = ", ".join(c.name for c in report.companions)
    print(f"report on {report.subject.name}" + (f" (+ {comps})" if comps else "")
          + f": {len(report.claims)} claims ("
          + ", ".join(f"{n} {v}" for v, n in counts.items()) + f"); wrote {out / 'report.html'}, "
          f"report.md, metrics.json and {len(report.figures)} figures in "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    broken = [(n, c) for n, c in report.checks.items() if c.part.unreachable]
    for name, chk in broken:  # the report is written, but Theorem 1 cannot apply
        missing = ", ".join(x.item for x in chk.verdict.not_computable)
        print(
            f"fodesign: {name}: Assumption 1 fails: followers {', '.join(chk.part.unreachable)}"
            f" are not reached from any leader; not computable: {missing}",
            file=sys.stderr,
        )
    return EXIT_CONDITIONS_FAIL if broken else EXIT_OK


def _check_run_sizes(args: argparse.Namespace, scenarios: list) -> None:
    """Every simulation of the report estimated before any work (issue 25, classes 8 and 17):
    ``--t-end 1e9`` ran the fair comparison for a minute, then failed naming
    ``simulation.t_end``; now exit 2 at once, naming ``--t-end`` when the user gave it."""
    from fodesign.errors import ResourceError
    from fodesign.report.build import QUICK
    from fodesign.report.run import REPORT_HISTORY, plan_runs
    from fodesign.simulation import check_run_size

    horizon = args.t_end if args.t_end is not None else (QUICK["t_end"] if args.quick else None)
    seen = set()
    for spec in plan_runs(scenarios, t_end=horizon):
        key = (spec.scenario.name, spec.t_end)
        if key in seen:
            continue
        seen.add(key)
        try:
            check_run_size(spec.scenario, t_end=spec.t_end, history=REPORT_HISTORY)
        except ResourceError as exc:  # the report has no --max-memory: the scenario's key
            msg = exc.message.replace(", or --max-memory GB,", " under 'simulation:'")
            raise ResourceError("--t-end" if args.t_end is not None else exc.field, msg) from None


def _tune_files(args: argparse.Namespace) -> tuple[dict | None, bool]:
    """``(files, shipped)``: the tune files the fair comparison evaluates -- the shipped ones by
    default, ``--tuned DIR``'s, or none with ``--retune`` -- each checked now (protocol and
    formulation hash), so a stale file is exit 2 before any work."""
    if args.no_fair_comparison:
        return None, False
    from fodesign.compare.fair import (
        FULL,
        QUICK,
        check_tune_files,
        fair_scenarios,
        shipped_files,
        tuned_from,
    )
    from fodesign.errors import ScenarioError

    if args.retune and args.tuned:
        raise ScenarioError("--retune", "expected either --retune or --tuned DIR, got both")
    opts = QUICK if args.quick else FULL
    names = fair_scenarios(args.scenario)
    _check_fair_scenarios(args.scenario, names, opts)  # a broken entry: exit 2 before any run
    if args.retune:
        return None, False
    if args.tuned:
        from fodesign.atomic import path_problem, shown_path

        problem = path_problem(args.tuned)  # a name too long to look up: exit 2, not 70
        if problem is not None:
            raise ScenarioError("--tuned", f"expected a folder, got {shown_path(args.tuned)} "
                                           f"({problem})")  # fmt: skip
        files = tuned_from(args.tuned, names)
        check_tune_files(files, opts, "--tuned")
        return files, False
    files = shipped_files(names)
    check_tune_files(files, opts)
    return files, True


def _check_fair_scenarios(scenario: str, names: list[str], opts) -> None:
    """Each scenario of the fair comparison loaded and its draws campaign built now (issue 25,
    classes 11 and 17): a broken ``report.fair`` or companion entry is an error naming the
    entry as the user wrote it, before the first tuning runs (it failed minutes later, named
    ``base``)."""
    from fodesign.errors import FodesignError, ScenarioError, echo
    from fodesign.scenario import load_scenario
    from fodesign.tune import draws_campaign

    declared = load_scenario(scenario).report.fair is not None
    for k, name in enumerate(names):
        if declared:
            field = f"report.fair[{k}]"
        else:  # the scenario itself, then its companions
            field = "scenario" if k == 0 else f"report.companions[{k - 1}]"
        try:
            draws_campaign(name, t_end=opts.horizon, step=opts.step)
        except FodesignError as exc:
            inner = "" if exc.field in ("base", "scenario") else f"{exc.field}: "
            raise ScenarioError(field, f"{echo(name)}: {inner}{exc.message}") from None


def _fair_comparison(args: argparse.Namespace, files: tuple[dict | None, bool],
                     command: str) -> FairComparison | None:  # fmt: skip
    """The report's fair comparison (issue 13), unless ``--no-fair-comparison``."""
    if args.no_fair_comparison:
        return None
    from fodesign.compare.fair import (
        FULL,
        QUICK,
        fair_comparison,
        fair_scenarios,
        shipped_solver_sensitivity,
        shipped_stability,
    )

    names = fair_scenarios(args.scenario)
    tuned, shipped = files

    def say(line: str) -> None:
        if not args.quiet:
            print(f"fodesign report: {line}", file=sys.stderr, flush=True)

    from fodesign.sweep import close_client, scheduler_client

    stability = shipped_stability() if shipped else None
    solver = shipped_solver_sensitivity() if shipped else None
    client = scheduler_client(args.scheduler, args.worker_timeout)  # None: a LocalCluster
    try:
        return fair_comparison(names, options=QUICK if args.quick else FULL, tuned_files=tuned,
                               shipped=shipped, stability=stability,
                               solver_sensitivity=solver, command=command,
                               workers=args.workers, client=client, say=say)  # fmt: skip
    finally:
        if client is not None:
            close_client(client)


def add_report(sub) -> None:
    """The ``fodesign report`` subcommand."""
    rp = sub.add_parser(
        "report",
        help="verification report: html, md, metrics.json, figures",
        description="The verification report: certificates, simulations of the "
        "proposed controller and the baselines, and every numerical claim of the "
        "paper next to our measurement with a verdict.",
    )
    rp.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    rp.add_argument("--out", metavar="DIR", required=True, help="output directory")
    rp.add_argument(
        "--t-end",
        type=float,
        metavar="T",
        help="horizon of the simulations [s] (scenario's default; 1 with --quick)",
    )
    rp.add_argument(
        "--quick",
        action="store_true",
        help="short horizons, few agents in the scaling sweep (for tests)",
    )
    rp.add_argument("--scaling-horizon", type=float, metavar="SECONDS",
                    help="horizon of the runtime sweep over Q = 5..1000 followers (history "
                         "soe) [s] (default: what fits ~1 minute; 0.2 with --quick)")  # fmt: skip
    rp.add_argument("--no-fair-comparison", action="store_true",
                    help="skip the fair comparison (tuned controllers judged on held-out seeds, "
                         "ablations)")  # fmt: skip
    rp.add_argument("--tuned", metavar="DIR",
                    help="evaluate the tune files of a previous report (its tuned/ folder) "
                         "instead of the shipped ones")  # fmt: skip
    rp.add_argument("--retune", action="store_true",
                    help="tune every controller afresh (stopping rule, issue 21) instead of "
                         "evaluating the shipped tune files (fodesign/tuned/); writes "
                         "DIR/tuned/")  # fmt: skip
    rp.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler for the fair comparison (default: a LocalCluster)",
    )
    rp.add_argument("--worker-timeout", type=float, default=60.0, metavar="SECONDS",
                    help="with --scheduler: wait this long for its first worker, then exit 2 "
                         "(default 60)")  # fmt: skip
    rp.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes: the fair comparison's LocalCluster workers, and the pool of the "
        "simulations and chaos tests (default: cores; the pool at most 2, 1 with --quick)",
    )
    rp.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
