"""``fodesign simulate``: outputs, the blow-up exit code, one-line errors on bad input."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

import fodesign
from fodesign.cli import main
from fodesign.scenario.load import parse_yaml
from fodesign.simulation import load_trajectory


def run(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors (e.g. an invalid --method choice)
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_short_run_writes_trajectory_plots_and_summary(tmp_path, capsys):
    out = tmp_path / "run"
    rc, stdout, stderr = run(["simulate", "paper", "--t-end", "0.05", "--out", str(out)], capsys)
    assert rc == 0, stderr
    tr = load_trajectory(out / "trajectory.npz")
    assert tr.blowup is None and tr.t[-1] == pytest.approx(0.05)
    for stem in (
        "states_s1",
        "states_s2",
        "states_s3",
        "controls",
        "observer_error",
        "adaptive_gains",
    ):
        assert (out / f"{stem}.png").stat().st_size > 0 and (out / f"{stem}.svg").exists()
    assert "final containment error" in stdout and "F5" in stdout and "max |u|" in stdout
    assert stderr == ""  # no progress bar for a run this short


def test_blowup_exits_3_with_one_line_and_partial_output(tmp_path, capsys):
    out = tmp_path / "blow"
    rc, stdout, stderr = run(["simulate", "--t-end", "0.4", "--out", str(out)], capsys)
    assert rc == 3
    lines = stderr.strip().splitlines()
    assert len(lines) == 1
    assert "t = 0.3" in lines[0] and "F4.s1" in lines[0] and "written" in lines[0]
    tr = load_trajectory(out / "trajectory.npz")
    assert tr.blowup is not None and tr.blowup.name == "F4.s1"
    assert tr.t[-1] < tr.blowup.t < 0.4 and np.all(np.isfinite(tr.y))
    assert (out / "states_s1.png").exists()


@pytest.mark.parametrize(
    "args, option",
    [(["--step", "0"], "--step"), (["--t-end", "-1"], "--t-end"), (["--method", "foo"], "--method"),
     (["--controller", "lqr"], "--controller"), (["--t-end", "0.1", "--step", "0.5"], "--step"),
     (["--save-every", "0"], "--save-every")],
)  # fmt: skip
def test_bad_input_exits_2_naming_the_option_and_writes_nothing(tmp_path, capsys, args, option):
    out = tmp_path / "nothing"
    rc, stdout, stderr = run(["simulate", "paper", *args, "--out", str(out)], capsys)
    assert rc == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and lines[0].startswith("fodesign: error:")
    assert not out.exists()


def test_baseline_controller_from_the_cli(tmp_path, capsys):
    out = tmp_path / "pid"
    rc, stdout, stderr = run(["simulate", "--controller", "pid", "--t-end", "0.05", "--out",
                              str(out)], capsys)  # fmt: skip
    assert rc in (0, 3), stderr
    tr = load_trajectory(out / "trajectory.npz")
    assert tr.controller == "pid" and tr.observer_error is None
    assert tr.state_names[:2] == ("F1.int1", "F1.int2")
    assert not (out / "observer_error.png").exists()


def test_a_registered_baseline_is_a_cli_choice(tmp_path, capsys, registered_baseline):
    out = tmp_path / "prop"
    rc, stdout, stderr = run(["simulate", "--controller", registered_baseline, "--t-end", "0.05",
                              "--out", str(out)], capsys)  # fmt: skip
    assert rc == 0, stderr
    assert load_trajectory(out / "trajectory.npz").controller == "prop"
    assert "prop controller" in stdout


def _scenario_file(tmp_path, edit) -> str:
    data = parse_yaml(fodesign.load_scenario("paper").source)
    edit(data)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


def test_negative_constant_delay_is_one_line_exit_2(tmp_path, capsys):
    def edit(d):
        d["followers"][2]["delay"] = -0.1

    out = tmp_path / "nothing"
    rc, stdout, stderr = run(["simulate", _scenario_file(tmp_path, edit), "--t-end", "0.05",
                              "--out", str(out)], capsys)  # fmt: skip
    lines = stderr.strip().splitlines()
    assert rc == 2 and len(lines) == 1, stderr
    assert lines[0].startswith("fodesign: error: followers[2].delay:") and "-0.1" in lines[0]
    assert "Traceback" not in stderr and not out.exists()


@pytest.mark.parametrize(("args", "field"), [
    # the option the user wrote (issue 25), not the scenario key it overrides
    (["--step", "1e-300"], "--step"), (["--t-end", "1e12"], "--t-end"),
    (["--t-end", "1", "--max-memory", "0.001"], "--max-memory"),
])  # fmt: skip
def test_oversized_run_is_refused_with_the_estimate(tmp_path, capsys, args, field):
    out = tmp_path / "nothing"
    rc, stdout, stderr = run(["simulate", "paper", *args, "--out", str(out)], capsys)
    lines = stderr.strip().splitlines()
    assert rc == 2 and len(lines) == 1, stderr
    assert lines[0].startswith(f"fodesign: error: {field}: needs ")
    assert "states; at most" in lines[0] and "--max-memory" in lines[0]
    assert not out.exists()


def test_c_controller_is_compiled_by_the_cli(tmp_path, capsys, monkeypatch):
    # the CLI (the composition root) builds the C controllers and hands them to simulate;
    # here codegen is replaced by CasADi controllers with the same interface
    import sys
    import types

    from fodesign.simulation import casadi_controller
    from fodesign.symbolic import follower_controller

    calls = []

    def compile_controller(scenario, i):
        calls.append(i)
        return casadi_controller(follower_controller(scenario, i))

    fake = types.SimpleNamespace(compile_controller=compile_controller,
                                 CompilerNotFoundError=FileNotFoundError)  # fmt: skip
    monkeypatch.setitem(sys.modules, "codegen", fake)
    out = tmp_path / "c"
    rc, stdout, stderr = run(["simulate", "--controller", "c", "--t-end", "0.05", "--out",
                              str(out)], capsys)  # fmt: skip
    assert rc == 0, stderr
    assert calls == list(range(5)) and load_trajectory(out / "trajectory.npz").controller == "c"


def test_c_controller_without_a_compiler_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    import sys
    import types

    def compile_controller(scenario, i):
        raise FileNotFoundError("no C compiler: cc not on PATH")

    fake = types.SimpleNamespace(compile_controller=compile_controller,
                                 CompilerNotFoundError=FileNotFoundError)  # fmt: skip
    monkeypatch.setitem(sys.modules, "codegen", fake)
    out = tmp_path / "nothing"
    rc, stdout, stderr = run(["simulate", "--controller", "c", "--out", str(out)], capsys)
    lines = stderr.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("fodesign: error: --controller:")
    assert not out.exists()


def test_out_that_is_a_file_is_refused_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("keep me")
    rc, stdout, stderr = run(["simulate", "paper", "--t-end", "0.05", "--out", str(blocker)],
                             capsys)  # fmt: skip
    lines = stderr.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("fodesign: error: --out:")
    assert blocker.read_text() == "keep me"


def test_history_soe_from_the_cli(tmp_path, capsys):
    out = tmp_path / "soe"
    argv = ["simulate", "repaired", "--t-end", "0.05", "--history", "soe", "--soe-tol", "1e-8",
            "--no-plots", "--out", str(out)]  # fmt: skip
    rc, stdout, stderr = run(argv, capsys)
    assert rc == 0, stderr
    tr = load_trajectory(out / "trajectory.npz")
    assert tr.options.history == "soe" and tr.options.solver_stats.soe_tol == 1e-8
    assert "history soe" in stdout and not list(out.glob("*.png"))


@pytest.mark.parametrize(("args", "option"), [
    (["--soe-tol", "-1"], "--soe-tol"), (["--soe-tol", "0.5"], "--soe-tol"),
])  # fmt: skip
def test_bad_soe_tol_exits_2(tmp_path, capsys, args, option):
    out = tmp_path / "x"
    rc, _, stderr = run(["simulate", "paper", "--t-end", "0.01", *args, "--out", str(out)],
                        capsys)  # fmt: skip
    assert rc == 2 and stderr.startswith(f"fodesign: error: {option}:"), stderr


def test_oversized_run_names_history_soe_as_the_way_out(tmp_path, capsys):
    out = tmp_path / "nothing"
    rc, _, stderr = run(["simulate", "paper", "--t-end", "2000", "--save-every", "100000",
                         "--max-memory", "1", "--out", str(out)], capsys)  # fmt: skip
    assert rc == 2 and "history: soe" in stderr and "--history soe" in stderr, stderr
    assert not out.exists()


def test_scenario_scale_writes_a_loadable_synthetic_scenario(tmp_path, capsys):
    rc, text, stderr = run(["scenario", "scale", "paper", "--followers", "7", "--seed", "2"],
                           capsys)  # fmt: skip
    assert rc == 0, stderr
    path = tmp_path / "big.yaml"
    path.write_text(text)
    sc = fodesign.load_scenario(str(path))
    assert sc.n_followers == 7 and sc.n_leaders == 2
    rc, again, _ = run(["scenario", "scale", "paper", "--followers", "7", "--seed", "2"], capsys)
    rc3, other, _ = run(["scenario", "scale", "paper", "--followers", "7", "--seed", "3"], capsys)
    assert again == text and other != text  # the seed, and only the seed, picks the topology
    rc, _, stderr = run(["scenario", "scale", "paper", "--followers", "0"], capsys)
    assert rc == 2 and stderr.startswith("fodesign: error: --followers:"), stderr
