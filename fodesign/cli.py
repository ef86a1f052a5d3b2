"""Command-line interface: the one composition root that wires the stages together.

Exit codes: 0 success (every condition holds), 1 a condition fails, 2 invalid input,
3 a detected blow-up. Invalid input prints one line ``fodesign: error: <field>: <message>``
on stderr and writes nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from fodesign.errors import (
    EXIT_BLOWUP,
    EXIT_CONDITIONS_FAIL,
    EXIT_INVALID_INPUT,
    EXIT_OK,
    BlowUpError,
    ScenarioError,
)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (its default code, kept explicit)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INVALID_INPUT, f"fodesign: error: {message}\n")


def write_json_atomic(path: str | Path, data: object) -> None:
    """Write JSON to ``path`` via a temporary file, so a failure leaves nothing half-written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _require_positive(*options: tuple[str, float | None]) -> None:
    """Reject a given option that is not a positive finite number (None = not given)."""
    for opt, val in options:
        if val is not None and not (math.isfinite(val) and val > 0):
            raise ScenarioError(opt, f"expected a positive number, got {val:g}")


# ----------------------------------------------------------------------------- commands
def _cmd_scenario(args: argparse.Namespace) -> int:
    from fodesign.scenario import list_scenarios, scenario_text

    if args.action == "list":
        from fodesign.scenario import load_scenario

        for name in list_scenarios():
            desc = load_scenario(name).description
            print(f"{name:12s} {desc}")
        return EXIT_OK
    if args.name is None:
        raise ScenarioError("scenario show", "expected a scenario name")
    text, _ = scenario_text(args.name)
    sys.stdout.write(text)
    return EXIT_OK


def _cmd_check(args: argparse.Namespace) -> int:
    from fodesign.check import format_check, run_check
    from fodesign.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    result = run_check(scenario, sdp=not args.no_sdp)
    if args.json:
        write_json_atomic(args.json, result)
    if not args.quiet:
        print(format_check(result))
    return EXIT_OK if result["verdict"]["ok"] else EXIT_CONDITIONS_FAIL


def _cmd_topology(args: argparse.Namespace) -> int:
    from fodesign.check import format_topology, run_topology

    result = run_topology(args.edges, args.leaders, sdp=not args.no_sdp)
    if args.json:
        write_json_atomic(args.json, result)
    if not args.quiet:
        print(format_topology(result))
    return EXIT_OK if result["verdict"]["ok"] else EXIT_CONDITIONS_FAIL


def _cmd_model(args: argparse.Namespace) -> int:
    from fodesign.scenario import load_scenario
    from fodesign.symbolic import latex_equations, model_summary

    scenario = load_scenario(args.scenario)
    summary = model_summary(scenario)
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {value}")
    if args.latex:
        print()
        for label, tex in latex_equations(scenario):
            print(f"% {label}\n{tex}\n")
    return EXIT_OK


def _cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from fodesign.metrics import hull_distance
    from fodesign.report.figures import write_simulation_figures
    from fodesign.scenario import load_scenario
    from fodesign.simulate import simulate, text_progress

    # validate every option before anything is built or written
    _require_positive(("--t-end", args.t_end), ("--step", args.step))
    if args.save_every is not None and args.save_every < 1:
        raise ScenarioError("--save-every", f"expected an integer >= 1, got {args.save_every}")
    scenario = load_scenario(args.scenario)
    t_end = scenario.simulation.t_end if args.t_end is None else args.t_end
    step = scenario.simulation.step if args.step is None else args.step
    if step > t_end:
        raise ScenarioError("--step", f"expected a step <= t_end ({t_end:g}), got {step:g}")
    # default: at most ~10 000 saved samples (the solver still uses every step)
    every = args.save_every or max(1, math.ceil(t_end / step / 10_000))
    out = Path(args.out) if args.out else Path("out") / scenario.name
    traj = simulate(scenario, controller=args.controller, faults=not args.no_faults,
                    t_end=t_end, step=step, method=args.method, save_every=every,
                    progress=text_progress())  # fmt: skip
    traj.save(out / "trajectory.npz")
    write_simulation_figures(traj, out)

    lay = traj.layout
    final = hull_distance(traj.followers[-1], traj.leaders[-1])
    print(f"{scenario.name}: {traj.controller} controller, {traj.options['method']}, "
          f"h = {step:g} s, t = {traj.t[-1]:g} of {t_end:g} s, wall {traj.wall_time:.2f} s")
    print("final containment error dist(s_i, Co{v_k}):  " + "  ".join(
        f"{nm} {d:.3g}" for nm, d in zip(lay.follower_names, final, strict=True)))
    umax = float(np.nanmax(np.abs(traj.controls))) if traj.controls.size else 0.0
    print(f"max |u| = {umax:.3g}; wrote {out / 'trajectory.npz'} and plots in {out}")
    if traj.blowup is not None:
        what = traj.blowup.message.removeprefix("blow-up ")  # main() prefixes "blow-up: "
        raise BlowUpError(f"{what}; partial trajectory (t <= {traj.t[-1]:.4g} s) "
                          f"and plots written to {out}")
    return EXIT_OK


def _cmd_codegen(args: argparse.Namespace) -> int:

    from codegen.embedded import DEFAULT_HORIZON, DEFAULT_TOL, write_embedded
    from fodesign.scenario import load_scenario

    _require_positive(("--dt", args.dt), ("--horizon", args.horizon), ("--tol", args.tol))
    scenario = load_scenario(args.scenario)
    out = Path(args.out) if args.out else Path("out") / scenario.name / "embedded"
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", f"expected a directory, got the file {str(out)!r}")
    horizon = DEFAULT_HORIZON if args.horizon is None else args.horizon
    tol = DEFAULT_TOL if args.tol is None else args.tol
    try:
        pkg = write_embedded(scenario, out, dt_min=args.dt, horizon=horizon, tol=tol)
    except ValueError as exc:  # dt, horizon or tol out of range (the message names it)
        raise ScenarioError("codegen", str(exc)) from None
    print(f"{scenario.name}: {len(pkg.followers)} embedded controllers in {out} "
          f"(dt >= {pkg.dt_min:g} s, kernel tol {pkg.tol:g} up to {pkg.horizon:g} s)")
    for f in pkg.followers:
        print(f"  {f.name}: {f.prefix}step.h  {f.kernel.n_modes} memory modes, "
              f"{f.ctx_bytes} bytes of context")
    print(f"build: make -C {out}   (library, ./example, ./bench)")
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    import shlex
    import time

    from fodesign.report.build import build_report, resolve_scenarios, write_report

    # validate every option before anything runs or is written
    _require_positive(("--t-end", args.t_end))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ScenarioError("--out", f"expected a directory, got the file {str(out)!r}")
    resolve_scenarios(args.scenario)  # unknown name / invalid file: exit 2 before any work
    t0 = time.perf_counter()
    parts = [args.scenario, "--out", str(out)]
    parts += (["--t-end", f"{args.t_end:g}"] if args.t_end is not None else []) + (
        ["--quick"] if args.quick else [])
    command = "fodesign report " + " ".join(shlex.quote(a) for a in parts)
    report = build_report(args.scenario, t_end=args.t_end, quick=args.quick, command=command,
                          progress=not args.quiet)  # fmt: skip
    write_report(report, out)
    counts: dict[str, int] = {}
    for c in report.metrics["claims"]:
        counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
    print(f"report on {report.subject.name}"
          + (f" (+ {report.companion.name})" if report.companion is not None else "")
          + f": {len(report.metrics['claims'])} claims ("
          + ", ".join(f"{n} {v}" for v, n in counts.items()) + f"); wrote {out / 'report.html'}, "
          f"report.md, metrics.json and {len(report.figures)} figures in "
          f"{time.perf_counter() - t0:.1f} s")  # fmt: skip
    return EXIT_OK


COMMANDS = {
    "scenario": _cmd_scenario,
    "check": _cmd_check,
    "topology": _cmd_topology,
    "model": _cmd_model,
    "codegen": _cmd_codegen,
    "simulate": _cmd_simulate,
    "report": _cmd_report,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``fodesign`` argument parser (exposed for documentation and tests)."""
    p = _Parser(prog="fodesign", description=__doc__.splitlines()[0])
    from fodesign import __version__

    p.add_argument("--version", action="version", version=f"fodesign {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("scenario", help="list built-in scenarios or print one as YAML")
    s.add_argument("action", choices=["list", "show"])
    s.add_argument("name", nargs="?")

    c = sub.add_parser("check", help="certificates, assumptions and gain conditions (18)-(19)")
    c.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    c.add_argument("--json", metavar="FILE", help="write the machine-readable result")
    c.add_argument("--no-sdp", action="store_true", help="skip the SDP cross-check")
    c.add_argument("-q", "--quiet", action="store_true", help="print nothing; use the exit code")

    t = sub.add_parser("topology", help="topology and Lyapunov certificate of an edge list")
    t.add_argument("edges", help="CSV with header source,target,weight (source -> target)")
    t.add_argument("--leaders", required=True, help="comma-separated leader names")
    t.add_argument("--json", metavar="FILE")
    t.add_argument("--no-sdp", action="store_true")
    t.add_argument("-q", "--quiet", action="store_true")

    m = sub.add_parser("model", help="sizes of the symbolic model; --latex for its equations")
    m.add_argument("scenario", nargs="?", default="paper")
    m.add_argument("--latex", action="store_true")
    g = sub.add_parser("codegen", help="standalone embedded C controllers (library, example)")
    g.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    g.add_argument("--out", metavar="DIR",
                   help="output directory (default out/<scenario>/embedded)")
    g.add_argument("--dt", type=float, metavar="H",
                   help="smallest control period [s] (default: the scenario's step)")
    g.add_argument("--horizon", type=float, metavar="T",
                   help="time over which the memory-kernel error bound holds [s] (default 1e4)")
    g.add_argument("--tol", type=float, help="relative error of the memory kernel (default 1e-6)")
    r = sub.add_parser("simulate", help="closed-loop simulation: trajectory.npz and plots")
    r.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    r.add_argument("--t-end", type=float, metavar="T", help="final time [s] (scenario's default)")
    r.add_argument("--step", type=float, metavar="H", help="time step [s] (scenario's default)")
    r.add_argument("--method", choices=["pece", "trapezoid"])
    r.add_argument("--controller", choices=["symbolic", "c", "pid", "type1"], default="symbolic",
                   help="proposed law (symbolic or compiled C) or a baseline of section 5.2")
    r.add_argument("--no-faults", action="store_true", help="fault-free comparison run")
    r.add_argument("--out", metavar="DIR", help="output directory (default out/<scenario>)")
    r.add_argument("--save-every", type=int, metavar="K",
                   help="keep every K-th step (default: at most ~10 000 samples)")
    rp = sub.add_parser("report", help="verification report: html, md, metrics.json, figures")
    rp.add_argument("scenario", nargs="?", default="paper", help="built-in name or YAML path")
    rp.add_argument("--out", metavar="DIR", required=True, help="output directory")
    rp.add_argument("--t-end", type=float, metavar="T",
                    help="horizon of the simulations [s] (scenario's default; 1 with --quick)")
    rp.add_argument("--quick", action="store_true",
                    help="short horizons, few agents in the scaling sweep (for tests)")
    rp.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fodesign`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ScenarioError as exc:
        print(f"fodesign: error: {exc}", file=sys.stderr)
        return EXIT_INVALID_INPUT
    except BlowUpError as exc:
        print(f"fodesign: blow-up: {exc}", file=sys.stderr)
        return EXIT_BLOWUP
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
