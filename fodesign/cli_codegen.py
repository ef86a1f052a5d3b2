"""``fodesign codegen``: the embedded C package (and FMUs) of a scenario (part of the
composition root, :mod:`fodesign.cli`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from fodesign.errors import (
    EXIT_OK,
    FodesignError,
)

#: What ``fodesign codegen`` writes into --out (headers, sources, Makefile, README, manifest).
CODEGEN_FILES = ("*.h", "*.c", "Makefile", "README.md", "*_manifest.json")


def cmd_codegen(args: argparse.Namespace) -> int:
    from codegen.embedded import DEFAULT_HORIZON, DEFAULT_TOL, write_embedded
    from fodesign.atomic import check_output_dir
    from fodesign.options import positive_options
    from fodesign.scenario import load_scenario

    # every option, then the output path, before anything is generated (issue 10)
    positive_options(("--dt", args.dt), ("--horizon", args.horizon), ("--tol", args.tol))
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


def add_codegen(sub) -> None:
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
