"""Hostile input through every CLI entry point: one case per class of issue 10.

Each case states the exit code it expects; every case asserts no ``Traceback`` on stderr, that an
exit 2 prints exactly one line naming the offending field, and that nothing is written on exit 2.
Cases that could exhaust memory or time run in a subprocess under a 2 GiB address-space limit
and a wall-time limit.
"""

from __future__ import annotations

import copy
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from fodesign.cli import main
from fodesign.scenario.load import scenario_text

ROOT = Path(__file__).resolve().parents[2]
MEMORY = 2 << 30  # bytes of address space a hostile case may use
WALL = 60.0  # seconds a hostile case may take


def base(name: str = "repaired") -> dict:
    return yaml.safe_load(scenario_text(name)[0])


def write(tmp: Path, data: dict | str, name: str = "case.yaml") -> Path:
    p = tmp / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return p


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str
    err: str
    seconds: float


def run_limited(args: list[str], cwd: Path) -> Outcome:
    """``fodesign ARGS`` in a subprocess with 2 GiB of address space."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))

    env = dict(os.environ, PYTHONPATH=str(ROOT), FODESIGN_CACHE_DIR=str(cwd / "cache"))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "fodesign.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=WALL, preexec_fn=limit)  # fmt: skip
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t0)


def run_inproc(args: list[str], capsys) -> Outcome:
    t0 = time.perf_counter()
    code = main(args)
    cap = capsys.readouterr()
    return Outcome(code, cap.out, cap.err, time.perf_counter() - t0)


def assert_clean(res: Outcome, code: int | set[int], field: str | None = None) -> None:
    codes = {code} if isinstance(code, int) else code
    assert res.code in codes, (res.code, res.err[-2000:])
    assert "Traceback" not in res.err, res.err[-2000:]
    if res.code == 2:
        lines = [ln for ln in res.err.splitlines() if ln.strip()]
        assert len(lines) == 1, res.err
        assert len(lines[0]) < 400, lines[0][:400]
        if field is not None:
            assert field in lines[0], lines[0]


def listing(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*")) if d.exists() else []


# ----------------------------------------------------------------------------- alias bombs
BOMB = """\
a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]
b: &b [*a,*a,*a,*a,*a,*a,*a,*a,*a]
c: &c [*b,*b,*b,*b,*b,*b,*b,*b,*b]
d: &d [*c,*c,*c,*c,*c,*c,*c,*c,*c]
e: &e [*d,*d,*d,*d,*d,*d,*d,*d,*d]
f: &f [*e,*e,*e,*e,*e,*e,*e,*e,*e]
g: &g [*f,*f,*f,*f,*f,*f,*f,*f,*f]
h: &h [*g,*g,*g,*g,*g,*g,*g,*g,*g]
i: &i [*h,*h,*h,*h,*h,*h,*h,*h,*h]
"""


@pytest.mark.parametrize("key", ["n_state", "order"])
def test_alias_bomb_is_refused_quickly_and_small(tmp_path, key):
    text = BOMB + f"name: bomb\n{key}: *i\n"
    res = run_limited(["check", str(write(tmp_path, text))], tmp_path)
    assert_clean(res, 2)
    assert res.seconds < 20


# ----------------------------------------------------------------------------- Assumption 1
def test_unreachable_follower_is_a_failed_condition_naming_it(tmp_path, capsys):
    d = base()
    d["topology"]["edges"] = [e for e in d["topology"]["edges"] if e["target"] != "F1"]
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, 1)
    assert "F1" in res.out + res.err and "Assumption 1" in res.out + res.err


def test_no_edges_is_a_failed_condition(tmp_path, capsys):
    d = base()
    d["topology"]["edges"] = []
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, {1, 2}, "topology")


# ----------------------------------------------------------------------------- expressions
@pytest.mark.parametrize(
    ("where", "expr"),
    [
        ("g_delayed", "sqrt(-1)"),
        ("g_delayed", "log(0)"),
        ("g_unknown", "log(-1) + s1"),
        ("uncertainty", "1/0"),
        ("g_distributed", "1" + "0" * 400),
    ],
    ids=["sqrt-negative", "log-zero", "log-negative", "division-by-zero", "huge-integer"],
)
def test_degenerate_follower_expression_rejected_at_load(tmp_path, capsys, where, expr):
    d = base()
    d["followers"][1][where][0] = expr
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, f"followers[1].{where}")


def test_degenerate_leader_dynamics_rejected_at_load(tmp_path, capsys):
    d = base()
    d["leaders"][0]["dynamics"][0] = "sqrt(-1)*v1"
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, "leaders[0]")


def test_unbounded_delay_is_a_failed_condition(tmp_path, capsys):
    d = base()
    d["followers"][2]["delay"] = "exp(t)"
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, 1)
    assert "unbounded" in res.out


@pytest.mark.parametrize("name", ["pi", "e", "t", "d", "v1", "s1", "sin"])
def test_reserved_parameter_names_rejected(tmp_path, capsys, name):
    d = base()
    d["parameters"][name] = 3
    res = run_inproc(["check", "--no-sdp", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, f"parameters.{name}")


def test_empty_file_says_so(tmp_path, capsys):
    res = run_inproc(["check", str(write(tmp_path, ""))], capsys)
    assert_clean(res, 2)
    assert "empty" in res.err


# ----------------------------------------------------------------------------- sizes
@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["simulate", "repaired", "--t-end", "1e12"], "--t-end"),  # the option given (issue 25)
        (["simulate", "repaired", "--step", "1e-300"], "--step"),
        (["codegen", "repaired", "--dt", "1e-300"], "--dt"),
    ],
)
def test_sizes_checked_before_allocating(tmp_path, args, field):
    out = tmp_path / "out"
    res = run_limited([*args, "--out", str(out)], tmp_path)
    assert_clean(res, 2, field)
    assert listing(out) == []


def test_correctors_bounded_in_validation(tmp_path):
    d = base()
    d["simulation"]["correctors"] = 1_000_000_000
    res = run_limited(["simulate", str(write(tmp_path, d)), "--out", str(tmp_path / "o")],
                      tmp_path)  # fmt: skip
    assert_clean(res, 2, "correctors")


# ----------------------------------------------------------------------------- output paths
@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["report", "repaired", "--quick", "--out", "/proc/fodesign-x"], "--out"),
        (["report", "repaired", "--quick", "--out", "{file}"], "--out"),
        (["check", "repaired", "--no-sdp", "--json", "{dir}"], "--json"),
        (["check", "repaired", "--no-sdp", "--json", "/proc/fodesign-x/r.json"], "--json"),
        (["simulate", "repaired", "--t-end", "0.1", "--out", "{file}"], "--out"),
        (["codegen", "repaired", "--out", "/proc/fodesign-x"], "--out"),
    ],
)
def test_bad_output_path_fails_before_computing(tmp_path, capsys, args, option):
    f = tmp_path / "a-file"
    f.write_text("keep")
    d = tmp_path / "a-dir"
    d.mkdir()
    args = [a.format(file=f, dir=d) for a in args]
    before = listing(tmp_path)
    res = run_inproc(args, capsys)
    assert_clean(res, 2, option)
    assert res.seconds < 10, "the path must be checked before any computation"
    assert listing(tmp_path) == before and f.read_text() == "keep"


@pytest.mark.parametrize("option", [["--tol", "-1"], ["--dt", "0"], ["--tol", "nan"]])
def test_codegen_bad_option_writes_nothing(tmp_path, capsys, option):
    out = tmp_path / "gen"
    res = run_inproc(["codegen", "repaired", "--out", str(out), *option], capsys)
    assert_clean(res, 2, option[0])
    assert not out.exists()


# ----------------------------------------------------------------------------- misleading
def test_negative_constant_delay_in_simulate(tmp_path, capsys):
    d = base()
    d["followers"][0]["delay"] = "-0.1"
    res = run_inproc(["simulate", str(write(tmp_path, d)), "--t-end", "0.05", "--out",
                      str(tmp_path / "o")], capsys)  # fmt: skip
    assert_clean(res, 2, "followers[0].delay")
    assert "threadpoolctl" not in res.err


def test_window_policy_error_names_the_scenario_key(tmp_path, capsys):
    res = run_inproc(["simulate", "paper", "--t-end", "4", "--out", str(tmp_path / "o")], capsys)
    # the paper's windows are negative half the time; under window_policy: error this is input
    assert res.code in (2, 3), res.err
    assert "Traceback" not in res.err
    if res.code == 2:
        assert "simulation.window_policy" in res.err and "window_policy=" not in res.err


# ----------------------------------------------------------------------------- edge lists
def test_csv_with_utf8_bom_is_accepted(tmp_path, capsys):
    csv = tmp_path / "edges.csv"
    csv.write_bytes("\ufeffsource,target,weight\nL1,F1,1\nF1,F2,1\n".encode())
    res = run_inproc(["topology", str(csv), "--leaders", "L1", "--no-sdp"], capsys)
    assert_clean(res, 0)


def test_csv_node_names_follow_the_scenario_rule(tmp_path, capsys):
    csv = tmp_path / "edges.csv"
    csv.write_text("source,target,weight\nL 1,F1,1\n")
    res = run_inproc(["topology", str(csv), "--leaders", "L 1", "--no-sdp"], capsys)
    assert_clean(res, 2)


# ----------------------------------------------------------------------------- the CLI's root
def test_extra_argument_rejected(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["scenario", "list", "extra"])
    assert exc.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_keyboard_interrupt_is_one_line_exit_130(monkeypatch, capsys):
    import fodesign.cli as cli

    def boom(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "check", boom)
    res = run_inproc(["check", "paper"], capsys)
    assert res.code == 130 and res.err.strip() == "fodesign: interrupted"


@pytest.mark.parametrize("debug", [False, True])
def test_internal_error_is_reported_as_a_bug(monkeypatch, capsys, debug):
    import fodesign.cli as cli

    def bug(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "check", bug)
    res = run_inproc([*(["--debug"] if debug else []), "check", "paper"], capsys)
    assert res.code == 70
    assert "internal error" in res.err and "please report" in res.err
    assert ("Traceback" in res.err) is debug


def test_every_subcommand_and_option_has_help():
    import argparse

    from fodesign.cli import build_parser

    parser = build_parser()
    missing = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                if not choice.help:
                    missing.append(f"subcommand {choice.dest}")
            for name, sub in action.choices.items():
                if not sub.description:
                    missing.append(f"{name}: description")
                for a in sub._actions:
                    if not isinstance(a, argparse._HelpAction) and not a.help:
                        missing.append(f"{name} {'/'.join(a.option_strings) or a.dest}")
    assert not missing, missing


# ----------------------------------------------------------------------------- other entry points
def test_model_rejects_a_degenerate_expression(tmp_path, capsys):
    d = base()
    d["followers"][3]["g_unknown"][1] = "log(0)*s2"
    res = run_inproc(["model", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, "followers[3].g_unknown")


def test_scenario_show_unknown_name(capsys):
    res = run_inproc(["scenario", "show", "no-such-scenario"], capsys)
    assert_clean(res, 2, "scenario")


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"vary": {"followers.*.no_such_key": {"uniform": [0, 1]}}}, "vary"),
        ({"vary": {"followers.*.faults.0.start": {"uniform": [5, 3]}}}, "vary"),
        ({"grid": {"controller.gamma3": []}}, "grid"),
        ({"cases": -3}, "cases"),
    ],
    ids=["unknown-path", "a-greater-than-b", "empty-grid", "negative-cases"],
)
def test_sweep_rejects_a_bad_campaign_before_running(tmp_path, capsys, change, field):
    campaign = {"name": "bad", "base": "repaired", "t_end": 0.05, "seed": 1, "cases": 2}
    campaign.update(change)
    out = tmp_path / "out"
    res = run_inproc(["sweep", str(write(tmp_path, campaign, "c.yaml")), "--out", str(out),
                      "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, field)
    assert listing(out) == []


# ----------------------------------------------------------------------------- mutations
HOSTILE_VALUES = [None, "", -1, 0, 1e308, -1e308, "nan", "inf", True, [], {}, "sqrt(-1)",
                  "log(0)", "x" * 5000, [[[[1]]]], 10**40, "s9", "__import__('os')", "1/0",
                  "exp(exp(exp(s1)))", "pi", 3.5]  # fmt: skip


def _leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _leaves(v, (*path, i))
    yield path


def _set(obj, path, value):
    for p in path[:-1]:
        obj = obj[p]
    obj[path[-1]] = value


try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover
    given = None

#: Set in the subprocess that runs the mutation tests under the memory limit.
INNER = "FODESIGN_HOSTILE_INNER"

if given is not None:
    _BASES = {name: base(name) for name in ("paper", "repaired")}
    _PATHS = {name: [p for p in _leaves(d) if p] for name, d in _BASES.items()}
    inner = pytest.mark.skipif(
        os.environ.get(INNER) != "1", reason="runs inside test_mutations_under_memory_limit"
    )

    def _mutant(name: str, data) -> dict:
        d = copy.deepcopy(_BASES[name])
        path = data.draw(st.sampled_from(_PATHS[name]))
        _set(d, path, data.draw(st.sampled_from(HOSTILE_VALUES)))
        return d

    @inner
    @settings(max_examples=30, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
    @given(st.sampled_from(["paper", "repaired"]), st.data())
    def test_mutated_builtin_scenarios_never_crash(tmp_path, capsys, name, data):
        path = write(tmp_path, _mutant(name, data))
        for args in (["check", "--no-sdp", "-q", str(path)], ["model", str(path)]):
            assert_clean(run_inproc(args, capsys), {0, 1, 2})

    @inner
    @settings(max_examples=6, deadline=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
    @given(st.sampled_from(["paper", "repaired"]), st.data())
    def test_mutated_builtin_scenarios_simulate_without_crashing(tmp_path, capsys, name, data):
        tmp = Path(tempfile.mkdtemp(dir=tmp_path))  # tmp_path is shared by every example
        path = write(tmp, _mutant(name, data))
        out = tmp / "sim"
        res = run_inproc(["simulate", str(path), "--t-end", "0.02", "--out", str(out)], capsys)
        assert_clean(res, {0, 1, 2, 3})  # 3: a detected blow-up is a result, not a crash
        if res.code == 2:
            assert listing(out) == []


def test_mutations_under_memory_limit(tmp_path):
    """The hypothesis mutations above, run in a subprocess limited to 2 GiB of address space."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))

    env = dict(os.environ, PYTHONPATH=str(ROOT), FODESIGN_CACHE_DIR=str(tmp_path / "cache"))
    env[INNER] = "1"
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", __file__, "-k",
         "mutated", "--basetemp", str(tmp_path / "inner")],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=600, preexec_fn=limit,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert re.search(r"^2 passed", proc.stdout, re.M), proc.stdout[-500:]
