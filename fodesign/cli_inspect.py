"""``fodesign scenario``, ``check``, ``topology`` and ``model``: the subcommands that read a
scenario or an edge list and print or write what they find (part of the composition root,
:mod:`fodesign.cli`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fodesign.cli_parser import Parser
from fodesign.errors import (
    EXIT_CONDITIONS_FAIL,
    EXIT_OK,
    ScenarioError,
)


# ----------------------------------------------------------------------------- commands
def cmd_scenario(args: argparse.Namespace) -> int:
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


def cmd_check(args: argparse.Namespace) -> int:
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


def cmd_topology(args: argparse.Namespace) -> int:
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


def cmd_model(args: argparse.Namespace) -> int:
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


def _not_an_input(path: str | None, option: str) -> None:
    """Refuse an output file that is one of the inputs just read, before any computation."""
    from fodesign.atomic import is_user_input
    from fodesign.errors import OutputPathError

    if path not in (None, "-") and is_user_input(path):
        msg = f"expected an output file, got {str(path)!r}, a file given as input"
        raise OutputPathError(option, f"{msg} (fodesign never overwrites its inputs)")


def add_scenario(sub) -> None:
    """The ``fodesign scenario`` subcommand."""
    s = sub.add_parser(
        "scenario",
        help="list built-in scenarios or print one as YAML",
        description="List the built-in scenarios and follower dynamics types, "
        "or print a built-in scenario (a starting point for your own file).",
    )
    sa = s.add_subparsers(
        dest="action", required=True, parser_class=Parser, help="list, or show NAME"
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


def add_check(sub) -> None:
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
    add_audit_outputs(c)


def add_audit_outputs(p) -> None:
    """The output options ``check`` and ``topology`` share."""
    p.add_argument("--json", metavar="FILE", help="write the machine-readable result")
    p.add_argument("--no-sdp", action="store_true", help="skip the SDP cross-check")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing; use the exit code")


def add_topology(sub) -> None:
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
    add_audit_outputs(t)


def add_model(sub) -> None:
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
