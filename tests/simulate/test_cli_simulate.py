"""``fodesign simulate``: outputs, the blow-up exit code, one-line errors on bad input."""

from __future__ import annotations

import numpy as np
import pytest

from fodesign.cli import main
from fodesign.simulate import load_trajectory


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
    for stem in ("states_s1", "states_s2", "states_s3", "controls", "observer_error",
                 "adaptive_gains"):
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
