"""``fodesign simulate``: the closed-loop run, its files and plots, with the compiled C
controller wired in here (part of the composition root, :mod:`fodesign.cli`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from fodesign.controller_names import COMPILED, PROPOSED
from fodesign.errors import (
    EXIT_OK,
    BlowUpError,
    FodesignError,
    ScenarioError,
)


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


def cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from fodesign.atomic import check_output_dir, staged_directory
    from fodesign.metrics import hull_distance
    from fodesign.options import integer, positive_options
    from fodesign.report.figures import write_simulation_figures
    from fodesign.scenario import load_scenario
    from fodesign.simulation import simulate, text_progress

    # validate every option before anything is built or written
    tol = None if isinstance(args.soe_tol, str) else args.soe_tol  # a rule's name: checked
    positive_options(("--t-end", args.t_end), ("--step", args.step),
                     ("--max-memory", args.max_memory), ("--soe-tol", tol))  # fmt: skip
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
    controller = _compiled_controllers(scenario) if args.controller == COMPILED else args.controller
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
        f"{scenario.name}: {traj.controller} controller, {traj.options.method}, "
        f"history {traj.options.history} ({traj.options.solver_stats.engine} loop), "
        f"h = {traj.options.step:g} s{_shortened(step, traj.options.step, t_end)}, "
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


def _shortened(asked: float, used: float, t_end: float) -> str:
    """`` (step 0.7 shortened: 2 equal steps end at t_end)`` when the grid changed the step."""
    if used == asked:
        return ""
    return f" (step {asked:g} shortened: {round(t_end / used)} equal steps end at t_end)"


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


def _warn_late_faults(scenario, t_end: float) -> None:
    """A scenario whose fault starts at or after its own t_end: say so once (stderr, exit 0)."""
    late = [f"followers[{i}].faults[{k}].start" for i, f in enumerate(scenario.followers)
            for k, w in enumerate(f.faults) if w.start >= t_end]  # fmt: skip
    if late:
        more = f" and {len(late) - 2} more" if len(late) > 2 else ""
        what = "this fault never acts" if len(late) == 1 else "these faults never act"
        print(f"fodesign: warning: {', '.join(late[:2])}{more}: not before simulation.t_end "
              f"({t_end:g} s): {what}", file=sys.stderr)  # fmt: skip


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


def _soe_tol_arg(text: str) -> float | str:
    """``--soe-tol``: a number, or a rule's name (``auto``); argparse reports anything else."""
    from fodesign.solver_names import SOE_TOL_RULES

    return text if text in SOE_TOL_RULES else float(text)


def add_simulate(sub) -> None:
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
    from fodesign.simulation.controllers import CONTROLLERS  # ids only: loads no solver
    from fodesign.solver_names import ENGINES, HISTORIES, HISTORY_CHOICES, METHODS, SOE_TOL_RULES

    r.add_argument("--method", choices=list(METHODS), help="solver (scenario's default)")
    r.add_argument("--history", choices=list(HISTORY_CHOICES),
                   help="Caputo history (scenario's default, fft): " + "; ".join(
                       f"{k}: {doc}" for k, doc in HISTORIES.items())
                   + "; auto: fft when it fits the memory, else soe")  # fmt: skip
    r.add_argument(
        "--soe-tol",
        type=_soe_tol_arg,
        metavar="TOL",
        help="relative kernel tolerance of --history soe (solver's default 1e-10), or auto: "
        + SOE_TOL_RULES["auto"],
    )
    r.add_argument("--engine", choices=list(ENGINES), default="auto",
                   help="where the solver's time loop runs: auto (default; C for --history soe "
                   "on a CasADi loop of at most 2048 states), python, or c")  # fmt: skip
    r.add_argument("--controller", choices=[*CONTROLLERS.names(), COMPILED], default=PROPOSED,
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
