"""Command-line interface: the one composition root that wires the stages together.

Exit codes: 0 success (every condition holds), 1 a condition fails, 2 invalid input,
3 a detected blow-up. Invalid input prints one line ``fodesign: error: <field>: <message>``
on stderr and writes nothing.
"""

from __future__ import annotations

import argparse
import math
import sys
import traceback
from collections.abc import Sequence
from pathlib import Path

from fodesign.errors import (
    EXIT_CONDITIONS_FAIL,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_INVALID_INPUT,
    EXIT_OK,
    BlowUpError,
    FodesignError,
    ScenarioError,
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (its default code, kept explicit)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INVALID_INPUT, f"fodesign: error: {message}\n")


def _require_positive(*options: tuple[str, float | None]) -> None:
    """Reject a given option that is not a positive finite number (None = not given)."""
    for opt, val in options:
        if val is not None and not (math.isfinite(val) and val > 0):
            raise ScenarioError(opt, f"expected a positive number, got {val:g}")


# ----------------------------------------------------------------------------- commands
def _cmd_scenario(args: argparse.Namespace) -> int:
    from fodesign.scenario import list_scenarios, load_scenario, scenario_text
    from fodesign.scenario.plants import PLANTS

    if args.action == "list":
        for name in list_scenarios():
            print(f"{name:12s} {load_scenario(name).description}")
        print("\nfollower dynamics types (dynamics: {type: ...}; the first is the default):")
        for entry in PLANTS.entries():
            print(f"  {entry.id:10s} {entry.display}: {entry.doc}")
        return EXIT_OK
    if args.action == "scale":
        from fodesign.options import integer
        from fodesign.scenario.synthetic import MAX_FOLLOWERS, scaled_scenario

        q = integer(args.followers, "--followers", lo=1, hi=MAX_FOLLOWERS)
        seed = integer(args.seed, "--seed", lo=0)
        _scenario_file(args.base)  # BASE: a built-in or a valid scenario file (a campaign: 2)
        sys.stdout.write(scaled_scenario(q, seed=seed, base=args.base).source)
        return EXIT_OK
    _scenario_file(args.name)  # only a scenario: never any file named
    text, _ = scenario_text(args.name)
    sys.stdout.write(text)
    return EXIT_OK


def _scenario_file(name: str) -> None:
    """A built-in name, or a .yaml/.yml file that is a valid scenario (else exit 2)."""
    from fodesign.errors import echo
    from fodesign.scenario import list_scenarios, load_scenario

    if name in list_scenarios():
        return
    if Path(name).suffix.lower() not in (".yaml", ".yml"):
        raise ScenarioError("scenario", f"expected a built-in name {list_scenarios()} or a "
                                        f".yaml/.yml scenario file, got {echo(name)}")  # fmt: skip
    load_scenario(name)  # a valid scenario, or exit 2 naming its field


def _cmd_check(args: argparse.Namespace) -> int:
    from fodesign.atomic import check_output_file, write_json
    from fodesign.check import format_check, run_check, to_json
    from fodesign.scenario import load_scenario

    if args.json:
        check_output_file(args.json, "--json")  # before any computation
    scenario = load_scenario(args.scenario)
    _not_an_input(args.json, "--json")
    result = run_check(scenario, sdp=not args.no_sdp)
    if args.json:
        write_json(args.json, to_json(result))
    if not args.quiet:
        print(format_check(result))
    return EXIT_OK if result.verdict.ok else EXIT_CONDITIONS_FAIL


def _cmd_topology(args: argparse.Namespace) -> int:
    from fodesign.atomic import check_output_file, write_json
    from fodesign.check import format_topology, run_topology, to_json

    if args.json:
        check_output_file(args.json, "--json")  # before any computation
    if args.json:  # the edge lists read (bounded, recorded) first: --json must be none of them
        from fodesign.check.compute import read_edges_csv

        for path in [args.edges, *(args.mode or ())]:
            if path is not None:
                read_edges_csv(path)
        _not_an_input(args.json, "--json")
    result = run_topology(args.edges, args.leaders, sdp=not args.no_sdp, modes=args.mode or ())
    if args.json:
        write_json(args.json, to_json(result))
    if not args.quiet:
        print(format_topology(result))
    return EXIT_OK if result.verdict.ok else EXIT_CONDITIONS_FAIL


def _cmd_model(args: argparse.Namespace) -> int:
    import json

    from fodesign.atomic import check_output_file, write_json
    from fodesign.scenario import load_scenario
    from fodesign.symbolic import format_summary, latex_equations, model_summary

    if args.json not in (None, "-"):
        check_output_file(args.json, "--json")  # before any computation
    scenario = load_scenario(args.scenario)
    _not_an_input(args.json, "--json")
    if args.latex:  # only the LaTeX: it is meant to be pasted or piped
        for label, tex in latex_equations(scenario, faults=not args.no_faults):
            print(f"% {label}\n{tex}\n")
        return EXIT_OK
    summary = model_summary(scenario, faults=not args.no_faults)
    if args.json == "-":
        print(json.dumps(summary, indent=2, allow_nan=False))
        return EXIT_OK
    if args.json is not None:
        write_json(args.json, summary)
    print(format_summary(summary))
    return EXIT_OK


def _compiled_controllers(scenario) -> object:
    """``--controller c``: the compiled C law of every follower (codegen), wired in here."""
    from fodesign.simulation import Callables

    try:
        import codegen
    except ImportError as exc:
        raise ScenarioError("--controller", f"expected the codegen package for 'c', got "
                                            f"ImportError: {exc}") from None  # fmt: skip
    try:
        ctrls = [codegen.compile_controller(scenario, i) for i in range(scenario.n_followers)]
    except codegen.CompilerNotFoundError as exc:
        raise ScenarioError("--controller", f"expected a C compiler for 'c', got {exc}") from None
    return Callables(ctrls, name="c", proposed_law=True)


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from fodesign.atomic import check_output_dir, staged_directory
    from fodesign.metrics import hull_distance
    from fodesign.options import integer, positive_options
    from fodesign.report.figures import write_simulation_figures
    from fodesign.scenario import load_scenario
    from fodesign.simulation import simulate, text_progress

    # validate every option before anything is built or written
    positive_options(("--t-end", args.t_end), ("--step", args.step),
                     ("--max-memory", args.max_memory), ("--soe-tol", args.soe_tol))  # fmt: skip
    if args.save_every is not None:
        integer(args.save_every, "--save-every", lo=1)
    scenario = load_scenario(args.scenario)
    t_end = scenario.simulation.t_end if args.t_end is None else args.t_end
    step = scenario.simulation.step if args.step is None else args.step
    if step > t_end:
        raise ScenarioError("--step", f"expected a step <= t_end ({t_end:g}), got {step:g}")
    # default: at most ~10 000 saved samples and ~256 MiB of saved states (a 1000-follower
    # network has 40 000); the solver still uses every step
    from fodesign.symbolic.layout import layout_of

    steps = min(t_end / step, 1e300)
    every = args.save_every or max(
        1, math.ceil(steps / 10_000), math.ceil(steps * 8 * layout_of(scenario).size / 2**28)
    )
    # every name the run writes, checked before it runs (a folder named trajectory.npz, a link)
    names = ["trajectory.npz"]
    if not args.no_plots:
        stems = [f"states_s{k + 1}" for k in range(scenario.n_state)]
        stems += ["controls", "observer_error", "adaptive_gains"]
        names += [f"{stem}.{ext}" for stem in stems for ext in ("png", "svg")]
    out = check_output_dir(Path(args.out) if args.out else Path("out") / scenario.name, "--out",
                           files=names)  # fmt: skip
    limit = None if args.max_memory is None else args.max_memory * 2**30
    controller = _compiled_controllers(scenario) if args.controller == "c" else args.controller
    if not args.no_faults and args.t_end is None:  # --t-end shorter than a fault: deliberate
        _warn_late_faults(scenario, t_end)
    if args.t_end is None:
        _warn_long_delays(scenario, t_end)
    try:
        traj = simulate(scenario, controller=controller, faults=not args.no_faults,
                        t_end=t_end, step=step, method=args.method, save_every=every,
                        history=args.history, soe_tol=args.soe_tol, engine=args.engine,
                        memory_limit=limit, progress=text_progress(t_end=t_end))  # fmt: skip
    except FodesignError as exc:  # name the option the user wrote, not the keyword
        field = _simulate_option(exc, args)
        if field == exc.field:
            raise
        raise type(exc)(field, exc.message) from None
    with staged_directory(out) as stage:  # moved into --out only once every file is made
        traj.save(stage / "trajectory.npz")
        if not args.no_plots:
            write_simulation_figures(traj, stage)

    lay = traj.layout
    final = hull_distance(traj.followers[-1], traj.leaders[-1])
    print(
        f"{scenario.name}: {traj.controller} controller, {traj.options['method']}, "
        f"history {traj.options['history']} ({traj.options['solver_stats']['engine']} loop), "
        f"h = {traj.options['step']:g} s{_shortened(step, traj.options['step'], t_end)}, "
        f"t = {traj.t[-1]:g} of {t_end:g} s, wall {traj.wall_time:.2f} s"
    )
    if len(final) <= 12:
        each = "  ".join(f"{nm} {d:.3g}" for nm, d in zip(lay.follower_names, final, strict=True))
    else:  # a large network: the spread, and who is worst
        worst = int(np.argmax(final))
        each = (f"max {final[worst]:.3g} ({lay.follower_names[worst]})  median "
                f"{float(np.median(final)):.3g}  min {float(np.min(final)):.3g} over "
                f"{len(final)} followers")  # fmt: skip
    print("final containment error dist(s_i, Co{v_k}):  " + each)
    umax = float(np.nanmax(np.abs(traj.controls))) if traj.controls.size else 0.0
    plots = "" if args.no_plots else f" and plots in {out}"
    # u is recomputed on the kept rows only: say so when they are thinned
    where = "" if every == 1 else f" (on the kept rows, 1 step in {every})"
    print(f"max |u| = {umax:.3g}{where}; wrote {out / 'trajectory.npz'}{plots}")
    if traj.blowup is not None:
        what = traj.blowup.message.removeprefix("blow-up ")  # main() prefixes "blow-up: "
        raise BlowUpError(
            f"{what}; partial trajectory (t <= {traj.t[-1]:.4g} s)"
            f"{'' if args.no_plots else ' and plots'} written to {out}"
        )
    return EXIT_OK


#: What ``fodesign codegen`` writes into --out (headers, sources, Makefile, README, manifest).
CODEGEN_FILES = ("*.h", "*.c", "Makefile", "README.md", "*_manifest.json")


def _shortened(asked: float, used: float, t_end: float) -> str:
    """`` (step 0.7 shortened: 2 equal steps end at t_end)`` when the grid changed the step."""
    if used == asked:
        return ""
    return f" (step {asked:g} shortened: {round(t_end / used)} equal steps end at t_end)"


def _warn_late_faults(scenario, t_end: float) -> None:
    """A scenario whose fault starts at or after its own t_end: say so once (stderr, exit 0)."""
    late = [f"followers[{i}].faults[{k}].start" for i, f in enumerate(scenario.followers)
            for k, w in enumerate(f.faults) if w.start >= t_end]  # fmt: skip
    if late:
        more = f" and {len(late) - 2} more" if len(late) > 2 else ""
        what = "this fault never acts" if len(late) == 1 else "these faults never act"
        print(f"fodesign: warning: {', '.join(late[:2])}{more}: not before simulation.t_end "
              f"({t_end:g} s): {what}", file=sys.stderr)  # fmt: skip


def _warn_long_delays(scenario, t_end: float) -> None:
    """A delay d_i(t) of (5) longer than the time run so far at every t <= t_end: the delayed
    term g_i1(s(t - d)) only ever reads the initial history; say so once (stderr, exit 0)."""
    import numpy as np
    import sympy as sp

    ts = np.linspace(0.0, t_end, 257)[1:]
    long = []
    for i, f in enumerate(scenario.followers):
        d = f.delay
        if d == 0 or all(g == 0 for g in f.g_delayed):
            continue
        syms = sorted(d.free_symbols, key=str)
        try:
            with np.errstate(all="ignore"):
                vals = sp.lambdify(syms, d, "numpy")(*([ts] * len(syms)))
                vals = np.broadcast_to(np.asarray(vals, dtype=float), ts.shape)
        except Exception:  # noqa: BLE001 - a warning never fails a run (the loader checked d)
            continue
        if np.all(vals > ts):
            long.append(f"followers[{i}].delay")
    if long:
        more = f" and {len(long) - 2} more" if len(long) > 2 else ""
        print(f"fodesign: warning: {', '.join(long[:2])}{more}: longer than the time run at "
              f"every t <= simulation.t_end ({t_end:g} s): the delayed term only sees the "
              "initial history", file=sys.stderr)  # fmt: skip


def _not_an_input(path: str | None, option: str) -> None:
    """Refuse an output file that is one of the inputs just read, before any computation."""
    from fodesign.atomic import is_user_input
    from fodesign.errors import OutputPathError

    if path not in (None, "-") and is_user_input(path):
        msg = f"expected an output file, got {str(path)!r}, a file given as input"
        raise OutputPathError(option, f"{msg} (fodesign never overwrites its inputs)")


def _simulate_option(exc: FodesignError, args: argparse.Namespace) -> str:
    """The command-line option behind a field of :func:`fodesign.simulate` (issue 25)."""
    from fodesign.errors import ResourceError

    if isinstance(exc, ResourceError) and args.max_memory is not None:
        return "--max-memory"  # the estimate is over the limit the user set
    given = {"t_end": args.t_end, "step": args.step, "soe_tol": args.soe_tol,
             "method": args.method, "history": args.history}  # fmt: skip
    key = exc.field.removeprefix("simulation.")
    if key in given and (given[key] is not None or exc.field == key):
        return "--" + key.replace("_", "-")
    return {"save_every": "--save-every", "engine": "--engine"}.get(exc.field, exc.field)


def _cmd_codegen(args: argparse.Namespace) -> int:
    from codegen.embedded import DEFAULT_HORIZON, DEFAULT_TOL, write_embedded
    from fodesign.atomic import check_output_dir
    from fodesign.scenario import load_scenario

    # every option, then the output path, before anything is generated (issue 10)
    _require_positive(("--dt", args.dt), ("--horizon", args.horizon), ("--tol", args.tol))
    if args.out:
        check_output_dir(args.out, "--out", files=CODEGEN_FILES)
    scenario = load_scenario(args.scenario)
    out = check_output_dir(args.out or Path("out") / scenario.name / "embedded", "--out",
                           files=CODEGEN_FILES)  # fmt: skip
    horizon = DEFAULT_HORIZON if args.horizon is None else args.horizon
    tol = DEFAULT_TOL if args.tol is None else args.tol
    try:  # validates and sizes everything first, then writes through a staging directory
        pkg = write_embedded(scenario, out, dt_min=args.dt, horizon=horizon, tol=tol,
                             fmu=args.fmu)  # fmt: skip
    except FodesignError as exc:  # name the command-line option, not the keyword
        opt = {"dt_min": "--dt", "horizon": "--horizon", "tol": "--tol", "out": "--out",
               "fmu": "--fmu"}  # fmt: skip
        if exc.field == "max_ctx_bytes":  # no option is beyond its default: the network is big
            msg = exc.message.replace(" (max_ctx_bytes)", "")
            raise type(exc)("scenario", f"{msg}; a larger --dt, a shorter --horizon or a larger "
                                        "--tol makes it smaller") from None  # fmt: skip
        raise type(exc)(opt.get(exc.field, exc.field), exc.message) from None
    print(
        f"{scenario.name}: {len(pkg.followers)} embedded controllers in {out} "
        f"(dt >= {pkg.dt_min:g} s, kernel tol {pkg.tol:g} up to {pkg.horizon:g} s)"
    )
    for f in pkg.followers:
        print(
            f"  {f.name}: {f.prefix}step.h  {f.kernel.n_modes} memory modes, "
            f"{f.ctx_bytes} bytes of context"
        )
    for m in pkg.fmus:
        print(f"  {m.follower}: {m.path}  FMI 2.0 Co-Simulation ({m.model_identifier})")
    print(f"build: make -C {out}   (library, ./example, ./bench)")
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from fodesign.cli_report import cmd_report

    return cmd_report(args)


def _cmd_sweep(args: argparse.Namespace) -> int:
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


def _cmd_tune(args: argparse.Namespace) -> int:
    from fodesign.cli_tune import cmd_tune

    return cmd_tune(args)


COMMANDS = {
    "scenario": _cmd_scenario,
    "check": _cmd_check,
    "topology": _cmd_topology,
    "model": _cmd_model,
    "codegen": _cmd_codegen,
    "simulate": _cmd_simulate,
    "report": _cmd_report,
    "sweep": _cmd_sweep,
    "tune": _cmd_tune,
}


def _add_scenario(sub) -> None:
    """The ``fodesign scenario`` subcommand."""
    s = sub.add_parser(
        "scenario",
        help="list built-in scenarios or print one as YAML",
        description="List the built-in scenarios and follower dynamics types, "
        "or print a built-in scenario (a starting point for your own file).",
    )
    sa = s.add_subparsers(
        dest="action", required=True, parser_class=_Parser, help="list, or show NAME"
    )
    sa.add_parser("list", help="built-in scenarios and follower dynamics types")
    sa.add_parser(
        "show", help="print a built-in scenario (or a scenario file) as YAML"
    ).add_argument(
        "name",
        help="built-in scenario name (see: fodesign scenario list) or a valid "
        ".yaml/.yml scenario file",
    )
    sc = sa.add_parser("scale", help="print a synthetic scenario with Q followers as YAML",
                       description="Cycle the follower models of BASE over Q followers with a "
                       "random topology in which every follower is reachable from a leader "
                       "(Assumption 1); e.g. fodesign scenario scale paper --followers 1000 "
                       "> big.yaml")  # fmt: skip
    sc.add_argument("base", help="built-in scenario name or YAML path whose models are cycled")
    sc.add_argument(
        "--followers", type=int, required=True, metavar="Q", help="number of followers (>= 1)"
    )
    sc.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="S",
        help="seed of the topology, weights and initial jitter (default 0)",
    )


def _add_check(sub) -> None:
    """The ``fodesign check`` subcommand."""
    c = sub.add_parser(
        "check",
        help="certificates, assumptions and gain conditions (18)-(19)",
        description="Audit a scenario: topology (Assumption 1, Lemma 6), the "
        "Lyapunov certificate P Omega_1 + Omega_1^T P = I with an SDP cross-check, "
        "Lipschitz bounds (Assumption 2), delay assumptions, FOU validity, "
        "Matignon, conditions (19) and ideal gains (18). Exit 0: all hold; "
        "1: a condition fails; 2: invalid input.",
    )
    c.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    _add_audit_outputs(c)


def _add_audit_outputs(p) -> None:
    """The output options ``check`` and ``topology`` share."""
    p.add_argument("--json", metavar="FILE", help="write the machine-readable result")
    p.add_argument("--no-sdp", action="store_true", help="skip the SDP cross-check")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing; use the exit code")


def _add_topology(sub) -> None:
    """The ``fodesign topology`` subcommand."""
    t = sub.add_parser(
        "topology",
        help="topology and Lyapunov certificate of an edge list (or of several modes)",
        description="Assumption 1, Lemma 6 (Omega_1 invertible, xi rows >= 0 "
        "summing to 1) and the Lyapunov certificate of a weighted edge list; with several "
        "lists (--mode FILE repeated), one common P for every mode of a switching topology, "
        "or the conflicting modes and a dwell-time bound.",
    )
    t.add_argument(
        "edges",
        nargs="?",
        default=None,
        help="CSV with header source,target,weight (source -> target)",
    )
    t.add_argument(
        "--mode",
        action="append",
        metavar="FILE",
        help="one more edge list, a mode of a switching topology (repeatable)",
    )
    t.add_argument("--leaders", required=True, help="comma-separated leader names")
    _add_audit_outputs(t)


def _add_model(sub) -> None:
    """The ``fodesign model`` subcommand."""
    m = sub.add_parser(
        "model",
        help="sizes of the symbolic model; --latex for its equations",
        description="Tables of the closed-loop model's sizes, layout, dynamics "
        "types and CasADi instruction counts, or its equations in LaTeX.",
    )
    m.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    out = m.add_mutually_exclusive_group()
    out.add_argument(
        "--latex",
        action="store_true",
        help="print only the LaTeX of every equation (labels as %% comments)",
    )
    out.add_argument(
        "--json",
        metavar="FILE",
        help="write the summary as JSON to FILE ('-': print only the JSON)",
    )
    m.add_argument("--no-faults", action="store_true", help="the fault-free model (u^F = u)")


def _add_codegen(sub) -> None:
    """The ``fodesign codegen`` subcommand."""
    g = sub.add_parser(
        "codegen",
        help="standalone embedded C controllers (library, example)",
        description="Generate the embedded C controller package (observer (6), "
        "law (9), adaptive laws (15)-(17), a sum-of-exponentials fractional "
        "integrator): headers, sources, Makefile, example and benchmark, with no "
        "malloc.",
    )
    g.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    g.add_argument(
        "--out", metavar="DIR", help="output directory (default out/<scenario>/embedded)"
    )
    g.add_argument(
        "--dt",
        type=float,
        metavar="H",
        help="smallest control period [s] (default: the scenario's step)",
    )
    g.add_argument(
        "--horizon",
        type=float,
        metavar="T",
        help="time over which the memory-kernel error bound holds [s] (default 1e4)",
    )
    g.add_argument(
        "--tol",
        type=float,
        help="relative error of the memory kernel, in [1e-13, 1e-2] (default 1e-6); "
        "dt, horizon and tol set its size, refused above 500 modes or 1 MiB of "
        "context per follower",
    )
    g.add_argument(
        "--fmu",
        action="store_true",
        help="also write one FMI 2.0 Co-Simulation FMU per follower, DIR/fmu/<follower>.fmu "
        "(sources and a compiled binary; needs a C compiler)",
    )


def _add_simulate(sub) -> None:
    """The ``fodesign simulate`` subcommand."""
    r = sub.add_parser(
        "simulate",
        help="closed-loop simulation: trajectory.npz and plots",
        description="Simulate the fractional closed loop (4)-(9), (13), "
        "(15)-(17) with its delays and faults; writes trajectory.npz and plots. "
        "Exit 3 (with the partial trajectory) when the run blows up.",
    )
    r.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    r.add_argument("--t-end", type=float, metavar="T", help="final time [s] (scenario's default)")
    r.add_argument("--step", type=float, metavar="H", help="time step [s] (scenario's default)")
    from fodesign.fde import ENGINES, HISTORIES, METHODS
    from fodesign.simulation import CONTROLLERS  # ids only: CasADi is not loaded for this

    r.add_argument("--method", choices=list(METHODS), help="solver (scenario's default)")
    r.add_argument("--history", choices=[*HISTORIES, "auto"],
                   help="Caputo history (scenario's default, fft): " + "; ".join(
                       f"{k}: {v.doc}" for k, v in HISTORIES.items())
                   + "; auto: fft when it fits the memory, else soe")  # fmt: skip
    r.add_argument(
        "--soe-tol",
        type=float,
        metavar="TOL",
        help="relative kernel tolerance of --history soe (solver's default 1e-10)",
    )
    r.add_argument("--engine", choices=list(ENGINES), default="auto",
                   help="where the solver's time loop runs: auto (default; C for --history soe "
                   "on a CasADi loop of at most 2048 states), python, or c")  # fmt: skip
    r.add_argument("--controller", choices=[*CONTROLLERS.names(), "c"], default="symbolic",
                   help="a registered controller (" + ", ".join(
                       f"{e.id}: {e.display}" for e in CONTROLLERS.entries())
                   + ") or c: the proposed law compiled to C (codegen)")  # fmt: skip
    r.add_argument("--no-faults", action="store_true", help="fault-free comparison run")
    r.add_argument("--out", metavar="DIR", help="output directory (default out/<scenario>)")
    r.add_argument(
        "--save-every",
        type=int,
        metavar="K",
        help="keep every K-th step (default: at most ~10 000 samples and ~256 MiB)",
    )
    r.add_argument(
        "--no-plots",
        action="store_true",
        help="write only trajectory.npz (the plots of 1000 followers take minutes)",
    )
    r.add_argument("--max-memory", type=float, metavar="GB",
                   help="memory the run may take [GiB] (default: half of the machine's); a "
                        "larger estimate is refused before the run")  # fmt: skip


def _add_sweep(sub) -> None:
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


def build_parser() -> argparse.ArgumentParser:
    """The ``fodesign`` argument parser (exposed for documentation and tests)."""
    p = _Parser(
        prog="fodesign",
        description="Design and verify fault-tolerant containment controllers for "
        "fractional-order multi-agent systems (Hu & Niazi: IT2 fuzzy logic, adaptive observers).",
    )
    from fodesign import __version__

    p.add_argument("--version", action="version", version=f"fodesign {__version__}")
    p.add_argument(
        "--debug",
        action="store_true",
        help="show the Python traceback of an internal error (for bug reports)",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_scenario(sub)
    _add_check(sub)
    _add_topology(sub)
    _add_model(sub)
    _add_codegen(sub)
    _add_simulate(sub)
    from fodesign.cli_report import add_report

    add_report(sub)
    _add_sweep(sub)
    from fodesign.cli_tune import add_tune

    add_tune(sub)
    return p


#: Longest field and message printed (a 400 KB key must not reach the terminal whole).
MAX_FIELD, MAX_MESSAGE = 100, 280


def _one_line(exc: FodesignError) -> str:
    """``field: message`` on one line, each part capped (the rest summarised by its length)."""

    def cap(text: str, limit: int) -> str:
        text = " ".join(str(text).split())  # one line, whatever the input held
        return text if len(text) <= limit else f"{text[: limit - 30]}... ({len(text)} characters)"

    message = cap(exc.message, MAX_MESSAGE)
    return f"{cap(exc.field, MAX_FIELD)}: {message}" if exc.field else message


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fodesign`` console script; returns the exit code.

    Every error fodesign reports derives from :class:`fodesign.errors.FodesignError` and prints
    one line with its own exit code; Ctrl-C prints one line and exits 130. Anything else is a
    bug: one line asking for a report, exit 70, and the traceback only with ``--debug``.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except FodesignError as exc:
        kind = "blow-up" if isinstance(exc, BlowUpError) else "error"
        print(f"fodesign: {kind}: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("fodesign: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # a bug: say so, and keep the traceback out of the user's way
        if getattr(args, "debug", False):
            traceback.print_exc()
        first = str(exc).splitlines()[0][:200] if str(exc) else ""
        print(
            f"fodesign: internal error ({type(exc).__name__}: {first}); please report it "
            "with the command line (rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
