"""Hostile input, round 3 (issue 25): outputs that never escape --out, inputs never overwritten,
schedulers that fail fast, sizes refused before work, undefined metrics.

Each case goes through the entry point where the class was found and asserts the exit code, no
``Traceback``, one capped line naming the user's option or field, nothing written on exit 2, no
byte changed outside ``--out`` and the user's files byte-identical.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import socket
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

from tests.hostile.test_hostile import assert_clean, listing, run_inproc, run_limited, write

TINY = {"name": "tiny", "base": "repaired", "t_end": 0.02, "step": 0.002, "seed": 1, "cases": 1,
        "samples": 100}  # fmt: skip


def snapshot(root: Path) -> dict[str, str]:
    """Every path below ``root`` (links not followed) with a hash of its bytes or its link."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = "dir"
    return out


@pytest.fixture
def elsewhere(tmp_path: Path) -> Path:
    """A folder outside --out with a file in it (what a planted link points to)."""
    d = tmp_path / "elsewhere"
    d.mkdir()
    (d / "precious.txt").write_text("keep me\n")
    return d


# ----------------------------------------------------------------------------- 1. symlinks
@pytest.mark.parametrize(
    ("cmd", "link", "to_dir"),
    [
        (["simulate", "repaired", "--t-end", "0.02"], "controls.png", False),
        (["simulate", "repaired", "--t-end", "0.02"], "trajectory.npz", False),
        (["report", "repaired", "--quick", "--no-fair-comparison"], "figures", True),
        (["report", "repaired", "--quick", "--no-fair-comparison"], "report.html", False),
        (["codegen", "repaired"], "Makefile", False),
    ],
    ids=["simulate-png", "simulate-npz", "report-figures", "report-html", "codegen-makefile"],
)
def test_a_link_planted_in_out_is_refused_before_any_work(tmp_path, capsys, elsewhere, cmd,
                                                          link, to_dir):  # fmt: skip
    out = tmp_path / "out"
    out.mkdir()
    (out / link).symlink_to(elsewhere if to_dir else elsewhere / "precious.txt")
    before, outside = snapshot(out), snapshot(elsewhere)
    res = run_inproc([*cmd, "--out", str(out)], capsys)
    assert_clean(res, 2, "--out")
    assert "symbolic link" in res.err and link in res.err
    assert res.seconds < 10, "refused before computing"
    assert snapshot(out) == before and snapshot(elsewhere) == outside


@pytest.mark.parametrize("link", ["results", "figures", "cases"])
def test_sweep_refuses_a_linked_subfolder(tmp_path, capsys, elsewhere, link):
    out = tmp_path / "out"
    out.mkdir()
    (out / link).symlink_to(elsewhere, target_is_directory=True)
    camp = write(tmp_path, TINY, "c.yaml")
    before, outside, user = snapshot(out), snapshot(elsewhere), camp.read_bytes()
    res = run_inproc(["sweep", str(camp), "--out", str(out), "-q", "--workers", "1"], capsys)
    assert_clean(res, 2, "--out")
    assert res.seconds < 10
    assert snapshot(out) == before and snapshot(elsewhere) == outside
    assert camp.read_bytes() == user


def test_the_write_layer_never_follows_a_link_planted_during_the_run(tmp_path, elsewhere):
    """A link that appears after the check (a race) is refused by the write itself."""
    from fodesign.atomic import check_output_dir, write_text
    from fodesign.errors import OutputPathError

    out = check_output_dir(tmp_path / "out", "--out", dirs=("figures",))
    out.mkdir()
    (out / "figures").symlink_to(elsewhere, target_is_directory=True)
    outside = snapshot(elsewhere)
    with pytest.raises(OutputPathError, match="symbolic link") as exc:
        write_text(out / "figures" / "a.png", "x")
    assert exc.value.field == "--out"
    (out / "b.txt").symlink_to(elsewhere / "precious.txt")
    with pytest.raises(OutputPathError, match="symbolic link"):
        write_text(out / "b.txt", "overwritten?")
    assert snapshot(elsewhere) == outside


# ----------------------------------------------------------------------------- 2. names in --out
@pytest.mark.parametrize(
    ("cmd", "name", "kind"),
    [
        (["simulate", "repaired", "--t-end", "0.02"], "trajectory.npz", "dir"),
        (["simulate", "repaired", "--t-end", "0.02"], "states_s1.svg", "dir"),
        (["report", "repaired", "--quick", "--no-fair-comparison"], "report.md", "dir"),
        (["report", "repaired", "--quick", "--no-fair-comparison"], "figures", "file"),
        (["codegen", "repaired"], "toy_network.h", "dir"),
        (["sweep", "{camp}", "-q", "--workers", "1"], "results.parquet", "dir"),
        (["sweep", "{camp}", "-q", "--workers", "1"], "results", "file"),
        (["sweep", "{camp}", "-q", "--workers", "1"], "cases", "file"),
    ],
    ids=[
        "sim-npz-dir",
        "sim-svg-dir",
        "report-md-dir",
        "report-figures-file",
        "codegen-h-dir",
        "sweep-parquet-dir",
        "sweep-results-file",
        "sweep-cases-file",
    ],  # fmt: skip
)
def test_a_wrong_kind_where_an_output_goes_is_refused_before_work(tmp_path, capsys, cmd, name,
                                                                  kind):  # fmt: skip
    out = tmp_path / "out"
    out.mkdir()
    if kind == "dir":
        (out / name).mkdir()
        (out / name / "inside").write_text("mine")
    else:
        (out / name).write_text("mine")
    camp = write(tmp_path, TINY, "c.yaml")
    before = snapshot(out)
    res = run_inproc([a.format(camp=camp) for a in cmd] + ["--out", str(out)], capsys)
    assert_clean(res, 2, "--out")
    assert name in res.err
    assert res.seconds < 10, "refused before computing"
    assert snapshot(out) == before


def test_staged_folder_checks_every_name_before_moving_one(tmp_path):
    """codegen moved 19 of 20 files before failing on the 20th: now none moves."""
    from fodesign.atomic import staged_directory, write_text
    from fodesign.errors import OutputPathError

    out = tmp_path / "out"
    out.mkdir()
    (out / "z.h").mkdir()
    before = snapshot(out)
    with pytest.raises(OutputPathError, match="z.h"), staged_directory(out) as stage:
        for name in ("a.h", "b.c", "z.h"):
            write_text(stage / name, name)
    assert snapshot(out) == before


# ----------------------------------------------------------------------------- 3. user's files
def test_sweep_never_overwrites_the_campaign_file_given(tmp_path, capsys):
    folder = tmp_path / "dir"
    folder.mkdir()
    camp = folder / "campaign.yaml"
    camp.write_text("# my campaign, with my comments\n" + yaml.safe_dump(TINY))
    before = snapshot(folder)
    res = run_inproc(["sweep", str(camp), "--out", str(folder), "-q", "--workers", "1"], capsys)
    assert_clean(res, 2, "--out")
    assert "campaign" in res.err
    assert snapshot(folder) == before


def test_a_sweeps_own_campaign_file_runs_again(tmp_path, capsys):
    out = tmp_path / "out"
    res = run_inproc(["sweep", str(write(tmp_path, TINY, "c.yaml")), "--out", str(out), "-q",
                      "--workers", "1"], capsys)  # fmt: skip
    assert_clean(res, 0)
    own = out / "campaign.yaml"
    text = own.read_bytes()
    # on its own folder: resumed (nothing to compute), the file left byte-identical
    res = run_inproc(["sweep", str(own), "--out", str(out), "-q", "--workers", "1"], capsys)
    assert_clean(res, 0)
    assert own.read_bytes() == text
    assert '"cases_reused": 1' in (out / "run.json").read_text()
    # into a new folder: the same campaign (same fingerprint, same resolved file)
    res = run_inproc(["sweep", str(own), "--out", str(tmp_path / "again"), "-q", "--workers",
                      "1"], capsys)  # fmt: skip
    assert_clean(res, 0)
    assert (tmp_path / "again" / "campaign.yaml").read_bytes() == text
    # 16b: a 0.02 s run has no window after the 5 s transient: undefined, not a number
    import pandas as pd

    df = pd.read_parquet(out / "results.parquet")
    assert df["rmse_after_transient"].isna().all() and df["rmse"].notna().all()


def test_tune_never_writes_over_its_scenario(tmp_path, capsys):
    """tune --out SCENARIO.yaml tuned first, then refused the write naming 'output'."""
    from tests.hostile.test_hostile import base

    src = write(tmp_path, base())
    before = snapshot(tmp_path)
    res = run_inproc(["tune", str(src), "--controller", "pid", "--budget", "3", "--horizon",
                      "0.02", "--step", "0.002", "--out", str(src), "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, "error: --out: ")
    assert "given as input" in res.err and res.seconds < 15
    assert snapshot(tmp_path) == before


# ----------------------------------------------------------------------------- 4. scenario show
@pytest.mark.parametrize("name", ["/etc/passwd", "{tmp}/notes.txt", "{tmp}/fake.yaml"])
def test_scenario_show_prints_only_scenarios(tmp_path, capsys, name):
    (tmp_path / "notes.txt").write_text("secret: 1\n")
    (tmp_path / "fake.yaml").write_text("root:x:0:0:root:/root:/bin/bash\n")
    res = run_inproc(["scenario", "show", name.format(tmp=tmp_path)], capsys)
    assert_clean(res, 2, "scenario")
    assert res.out == ""


def test_scenario_show_prints_a_scenario_file(tmp_path, capsys):
    from fodesign.scenario.load import scenario_text

    path = write(tmp_path, scenario_text("repaired")[0], "mine.yml")
    res = run_inproc(["scenario", "show", str(path)], capsys)
    assert_clean(res, 0)
    assert res.out == path.read_text()


# ----------------------------------------------------------------------------- 5-7. schedulers
@pytest.fixture
def silent_service():
    """A TCP service that accepts connections and never answers (like an HTTP server)."""
    srv = socket.create_server(("127.0.0.1", 0))
    conns: list[socket.socket] = []
    stop = threading.Event()

    def serve() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                conns.append(srv.accept()[0])
            except OSError:
                continue

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    th.join()
    for c in conns:
        c.close()
    srv.close()


def _sweep(tmp_path, capsys, *extra):
    out = tmp_path / "out"
    camp = write(tmp_path, TINY, "c.yaml")
    res = run_inproc(["sweep", str(camp), "--out", str(out), "-q", *extra], capsys)
    return res, out


def test_a_service_that_is_not_dask_fails_fast(tmp_path, capsys, silent_service):
    res, out = _sweep(tmp_path, capsys, "--scheduler", silent_service)
    assert_clean(res, 2, "--scheduler")
    assert "handshake" in res.err and res.seconds < 15
    assert listing(out) == []


def test_a_closed_port_fails_fast(tmp_path, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    res, out = _sweep(tmp_path, capsys, "--scheduler", f"tcp://127.0.0.1:{port}")
    assert_clean(res, 2, "--scheduler")
    assert res.seconds < 15 and listing(out) == []


def test_a_scheduler_without_workers_times_out_naming_it(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        res, out = _sweep(tmp_path, capsys, "--scheduler", cluster.scheduler_address,
                          "--worker-timeout", "1")  # fmt: skip
    assert_clean(res, 2, "--scheduler")
    assert "--worker-timeout" in res.err and "worker" in res.err
    assert listing(out) == [], "run.json must not be written before a worker is there"


@pytest.mark.parametrize("address", ["tls://127.0.0.1:8786", "ucx://127.0.0.1:8786",
                                     "ws://127.0.0.1:8786", "tcp://"])  # fmt: skip
def test_unsupported_scheduler_protocols_are_refused(tmp_path, capsys, address):
    res, out = _sweep(tmp_path, capsys, "--scheduler", address)
    assert_clean(res, 2, "--scheduler")
    assert res.seconds < 10 and listing(out) == []


@pytest.mark.parametrize(
    "cmd",
    [
        ["sweep", "{camp}", "--out", "{out}", "-q"],
        ["tune", "repaired", "--controller", "pid", "--budget", "3", "--out", "{out}/t.json"],
        ["report", "repaired", "--quick", "--out", "{out}"],
    ],
    ids=["sweep", "tune", "report"],
)
def test_workers_are_capped(tmp_path, capsys, cmd):
    out = tmp_path / "out"
    camp = write(tmp_path, TINY, "c.yaml")
    args = [a.format(camp=camp, out=out) for a in cmd] + ["--workers", "10000"]
    res = run_inproc(args, capsys)
    assert_clean(res, 2, "--workers")
    assert "cores" in res.err and res.seconds < 10
    assert listing(out) == []


# ----------------------------------------------------------------------------- 8. sizes first
def test_case_count_is_checked_before_any_grid_value(tmp_path):
    camp = dict(TINY, grid={f"followers.{i}.initial.0": np.linspace(-1, 1, 11_000).tolist()
                            for i in range(8)})  # fmt: skip
    out = tmp_path / "out"
    res = run_limited(["sweep", str(write(tmp_path, camp, "c.yaml")), "--out", str(out), "-q"],
                      tmp_path)  # fmt: skip
    assert_clean(res, 2, "cases")
    assert res.seconds < 30 and listing(out) == []


def test_grid_values_are_bounded(tmp_path, capsys):
    camp = dict(TINY, cases=1, grid={"controller.gamma3": list(range(1, 1002))})
    out = tmp_path / "out"
    res = run_inproc(["sweep", str(write(tmp_path, camp, "c.yaml")), "--out", str(out), "-q"],
                     capsys)  # fmt: skip
    assert_clean(res, 2, "grid")
    assert res.seconds < 10 and listing(out) == []


@pytest.mark.parametrize(
    ("change", "field"), [({"t_end": 1e9}, "t_end"), ({"t_end": 1.0, "step": 1e-12}, "step")]
)
def test_campaign_too_large_for_memory_is_refused_before_running(tmp_path, capsys, change,
                                                                 field):  # fmt: skip
    out = tmp_path / "out"
    res = run_inproc(["sweep", str(write(tmp_path, dict(TINY, **change), "c.yaml")), "--out",
                      str(out), "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, field)
    assert "memory" in res.err and res.seconds < 10 and listing(out) == []


@pytest.mark.parametrize(
    ("cmd", "option"),
    [
        (["report", "repaired", "--quick", "--t-end", "1e9", "--out", "{out}"], "--t-end"),
        (["tune", "repaired", "--controller", "pid", "--horizon", "1e9", "--out", "{out}/t.json"],
         "--horizon"),
        (["tune", "repaired", "--controller", "pid", "--horizon", "1", "--step", "1e-12",
          "--out", "{out}/t.json"], "--step"),
    ],
    ids=["report-t-end", "tune-horizon", "tune-step"],
)  # fmt: skip
def test_a_run_too_large_is_refused_before_any_work_naming_the_option(tmp_path, capsys, cmd,
                                                                      option):  # fmt: skip
    """The report ran its fair comparison for a minute before refusing --t-end 1e9 as
    'simulation.t_end'; tune named its draws campaign's 't_end' for --horizon."""
    out = tmp_path / "out"
    res = run_inproc([a.format(out=out) for a in cmd] + ["-q"], capsys)
    assert_clean(res, 2, f"error: {option}: ")
    assert "memory" in res.err and "--max-memory" not in res.err  # neither command has it
    assert res.seconds < 15 and listing(out) == []


# ----------------------------------------------------------------------------- 9. huge files
@pytest.mark.parametrize(
    ("cmd", "field"),
    [
        (["check", "{big}"], "scenario"),
        (["scenario", "show", "{big}"], "scenario"),
        (["sweep", "{big}", "--out", "{tmp}/out", "-q"], "campaign"),
        (["topology", "{big}", "--leaders", "L1"], "big"),
    ],
    ids=["check", "scenario-show", "sweep", "topology"],
)
def test_a_huge_input_file_is_refused_before_it_is_read(tmp_path, cmd, field):
    big = tmp_path / "big.yaml"
    with open(big, "wb") as fh:  # sparse: 2 GiB that cost nothing on disk
        fh.truncate(2 << 30)
    res = run_limited([a.format(big=big, tmp=tmp_path) for a in cmd], tmp_path)
    assert_clean(res, 2, field)
    assert "MiB" in res.err and res.seconds < 20
    assert not (tmp_path / "out").exists()


def test_a_fifo_is_not_read(tmp_path, capsys):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    res = run_inproc(["check", str(fifo)], capsys)
    assert_clean(res, 2, "scenario")
    assert res.seconds < 5


# ----------------------------------------------------------------------------- 16b. metrics
def test_metrics_on_an_empty_or_one_point_window_are_undefined():
    from fodesign.metrics import chatter_index, containment_metrics, rmse

    t = np.linspace(0.0, 5.0, 501)
    leaders = np.broadcast_to(np.array([[0.0, 0, 0], [1.0, 0, 0]]), (t.size, 2, 3))
    followers = np.stack([0.5 + 0 * t, np.exp(-t), 0 * t], 1)[:, None, :]
    u = np.sin(t)[:, None, None] * np.ones((1, 1, 3))
    m = containment_metrics(t, followers, leaders, band=0.02, transient=5.0, controls=u)
    assert m.rmse_after_transient is None  # [5, 5]: one sample, no time average
    assert m.max_abs_u_after_transient is None and m.chatter_index.after_transient is None
    assert m.rmse is not None and math.isfinite(m.rmse)
    assert math.isnan(rmse(t, np.exp(-t), after=5.0))
    assert math.isnan(chatter_index(t[:2], u[:2]))
    longer = np.linspace(0.0, 6.0, 601)
    lf = np.stack([0.5 + 0 * longer, np.exp(-longer), 0 * longer], 1)[:, None, :]
    ll = np.broadcast_to(leaders[:1], (longer.size, 2, 3))
    m6 = containment_metrics(longer, lf, ll, band=0.02, transient=5.0)
    # on [5, 6] the distance is exp(-t): its time-weighted RMS, by the exact integral
    exact = math.sqrt((math.exp(-10) - math.exp(-12)) / 2)
    assert m6.rmse_after_transient == pytest.approx(exact, rel=1e-4)


# ----------------------------------------------------------------------------- 14. resume
@pytest.mark.parametrize(
    "edit",
    [
        lambda row: row.pop("status"),
        lambda row: row.update(status=7),
        lambda row: row.update(case="zero"),
        lambda row: row.update(final_error=[1, 2]),
    ],
    ids=["missing-status", "bad-status", "bad-case", "list-metric"],
)
def test_resume_recomputes_a_case_whose_row_is_broken(tmp_path, capsys, edit):
    import json

    out = tmp_path / "out"
    camp = write(tmp_path, TINY, "c.yaml")
    args = ["sweep", str(camp), "--out", str(out), "-q", "--workers", "1"]
    assert_clean(run_inproc(args, capsys), 0)
    case = out / "results" / "case-000000.json"
    doc = json.loads(case.read_text())
    edit(doc["row"])
    case.write_text(json.dumps(doc))
    res = run_inproc(args, capsys)
    assert_clean(res, 0)
    assert json.loads((out / "run.json").read_text())["cases_computed"] == 1


# ----------------------------------------------------------------------------- 15. edges
def _with_weight(tmp_path: Path, w: float) -> Path:
    from tests.hostile.test_hostile import base

    d = base()
    d["topology"]["edges"][0]["weight"] = w
    return write(tmp_path, d)


@pytest.mark.parametrize("w", [1e15, 1e-15, 1e308])
def test_edge_weights_at_the_edges_are_refused_naming_the_edge(tmp_path, capsys, w):
    res = run_inproc(["check", str(_with_weight(tmp_path, w)), "-q"], capsys)
    assert_clean(res, 2, "topology.edges[0].weight")
    res = run_inproc(["simulate", str(_with_weight(tmp_path, w)), "--t-end", "0.01", "--out",
                      str(tmp_path / "o")], capsys)  # fmt: skip
    assert_clean(res, 2, "topology.edges[0].weight")
    assert listing(tmp_path / "o") == []


@pytest.mark.parametrize(
    ("row", "field"),
    [
        ("L1,F1,1e15", "edges.csv line 2"),
        ("L1,F1,1e-15", "edges.csv line 2"),
        ("L1," + "F" * 200_000 + ",1", "edges.csv line 2"),
        ('L1,"F1\nF2",1', "edges.csv line 2"),  # a newline in a quoted name: not another row
    ],
    ids=["huge-weight", "tiny-weight", "200k-name", "newline-in-name"],
)
def test_edge_list_rows_at_the_edges(tmp_path, capsys, row, field):
    csv = tmp_path / "edges.csv"
    csv.write_text(f"source,target,weight\n{row}\nF1,F2,1\n")
    res = run_inproc(["topology", str(csv), "--leaders", "L1", "--no-sdp"], capsys)
    assert_clean(res, 2, field)


def test_scenario_scale_refuses_a_campaign_as_base(tmp_path, capsys):
    res = run_inproc(["scenario", "scale", str(write(tmp_path, TINY, "c.yaml")), "--followers",
                      "3"], capsys)  # fmt: skip
    assert_clean(res, 2)
    assert res.out == ""


LONG = "x" * 300  # one path component longer than any file system's 255


@pytest.mark.parametrize(
    ("cmd", "field"),
    [
        (["check", LONG], "scenario"),
        (["simulate", LONG, "--out", "o"], "scenario"),
        (["tune", LONG, "--controller", "pid", "--out", "t.json"], "scenario"),
        (["codegen", LONG, "--out", "o"], "scenario"),
        (["report", LONG, "--quick", "--out", "o"], "scenario"),
        (["sweep", LONG, "--out", "o"], "campaign"),
        (["sweep", "{campaign}", "--out", "o"], "base"),
        (["simulate", "repaired", "--out", f"{LONG}/o"], "--out"),
        (["report", "repaired", "--quick", "--out", f"{LONG}/o"], "--out"),
        (["codegen", "repaired", "--out", f"{LONG}/o"], "--out"),
        (["tune", "repaired", "--controller", "pid", "--out", f"{LONG}.json"], "--out"),
        (["check", "repaired", "--json", f"{LONG}.json"], "--json"),
        (["report", "repaired", "--quick", "--tuned", LONG, "--out", "o"], "--tuned"),
    ],
    ids=["check", "simulate", "tune", "codegen", "report", "sweep", "campaign-base",
         "simulate-out", "report-out", "codegen-out", "tune-out", "check-json", "tuned"],
)  # fmt: skip
def test_a_path_too_long_to_look_up_is_bad_input(tmp_path, capsys, monkeypatch, cmd, field):
    """pathlib raises for a name the file system cannot hold (OSError: File name too long):
    every entry point said 'internal error' (exit 70) for a path the user wrote."""
    monkeypatch.chdir(tmp_path)
    write(tmp_path, dict(TINY, base=LONG), "c.yaml")
    res = run_inproc([a.format(campaign="c.yaml") for a in cmd], capsys)
    assert_clean(res, 2, f"error: {field}:")
    assert "File name too long" in res.err and re.search(r"\(30[0-9] characters\)", res.err)
    assert listing(tmp_path) == ["c.yaml"]


def test_tune_names_the_scenario_it_was_given(tmp_path, capsys):
    res = run_inproc(["tune", "nosuch", "--controller", "pid", "--out", str(tmp_path / "t.json")],
                     capsys)  # fmt: skip
    assert_clean(res, 2, "error: scenario: ")  # was 'base:', the draws campaign's key
    assert "'nosuch'" in res.err and listing(tmp_path) == []


# ----------------------------------------------------------------------------- 17. names
def test_a_huge_campaign_key_is_echoed_capped(tmp_path, capsys):
    camp = dict(TINY, vary={"x" * 300_000: {"uniform": [0, 1]}})
    res = run_inproc(["sweep", str(write(tmp_path, camp, "c.yaml")), "--out",
                      str(tmp_path / "out"), "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, "vary.xxx")  # assert_clean: one line under 400 characters
    assert "300005 characters" in res.err
    assert listing(tmp_path / "out") == []


@pytest.mark.parametrize(
    ("extra", "option"),
    [
        (["--history", "soe", "--soe-tol", "0.5"], "--soe-tol"),
        (["--max-memory", "1e-6"], "--max-memory"),
        (["--step", "1e-9"], "--step"),
    ],
)
def test_simulate_names_the_option_the_user_wrote(tmp_path, capsys, extra, option):
    out = tmp_path / "o"
    res = run_inproc(["simulate", "repaired", "--t-end", "0.01", *extra, "--out", str(out)],
                     capsys)  # fmt: skip
    assert_clean(res, 2, option)
    assert "simulation." not in res.err.split(":")[2] and listing(out) == []


# ----------------------------------------------------------------------------- 3b. --json
@pytest.mark.parametrize("cmd", ["check", "model", "topology"])
def test_json_output_never_replaces_the_input(tmp_path, capsys, cmd):
    from tests.hostile.test_hostile import base

    if cmd == "topology":
        src = tmp_path / "edges.csv"
        src.write_text("source,target,weight\nL1,F1,1\nF1,F2,1\n")
        args = ["topology", str(src), "--leaders", "L1", "--no-sdp", "--json", str(src)]
    else:
        src = write(tmp_path, base())
        args = [cmd, str(src), "--json", str(src)] + (["--no-sdp"] if cmd == "check" else [])
    before = snapshot(tmp_path)
    res = run_inproc(args, capsys)
    assert_clean(res, 2, "--json")
    assert res.seconds < 10 and snapshot(tmp_path) == before


# ----------------------------------------------------------------------------- 16. late faults
def test_a_fault_after_t_end_is_a_warning(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    d["simulation"]["t_end"] = 0.02  # the scenario's own horizon ends before its faults
    out = tmp_path / "o"
    res = run_inproc(["simulate", str(write(tmp_path, d)), "--no-plots", "--out", str(out)],
                     capsys)  # fmt: skip
    assert_clean(res, 0)
    warn = [ln for ln in res.err.splitlines() if "warning" in ln and "faults" in ln]
    assert len(warn) == 1 and "followers[0].faults[0].start" in warn[0] and "never" in warn[0]
    # a shorter --t-end is deliberate: no warning
    res = run_inproc(["simulate", "repaired", "--t-end", "0.02", "--no-plots", "--out",
                      str(out)], capsys)  # fmt: skip
    assert_clean(res, 0)
    assert "warning" not in res.err


def test_a_vanishing_fuzzy_spread_is_refused_naming_it(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    d["fuzzy"]["sets"][0][0]["lower_spread"] = 1e-300  # 0.5 / sigma^2: ZeroDivisionError
    out = tmp_path / "o"
    res = run_inproc(["simulate", str(write(tmp_path, d)), "--t-end", "0.02", "--no-plots",
                      "--out", str(out)], capsys)  # fmt: skip
    assert_clean(res, 2, "fuzzy.sets[0][0].lower_spread")
    assert listing(out) == []


def test_a_dwell_longer_than_any_run_keeps_the_first_mode(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base("switching")
    d["topology"]["switching"]["dwell"] = 1e16  # 1e19 steps per dwell: OverflowError
    out = tmp_path / "o"
    res = run_inproc(["simulate", str(write(tmp_path, d)), "--t-end", "0.02", "--no-plots",
                      "--no-faults", "--out", str(out)], capsys)  # fmt: skip
    assert_clean(res, 0)
    from fodesign.simulation import load_trajectory

    sw = load_trajectory(out / "trajectory.npz").options.switching
    assert sw["dwell_steps"] > 20 and sw["dwell"] > 0.02  # one interval covers the run


def test_a_delay_longer_than_the_run_is_a_warning(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    d["simulation"]["t_end"] = 1.0
    d["followers"][1]["delay"] = "5"  # g_i1 would only ever read the initial history
    d["followers"][2]["delay"] = "0.5 + 0.7*sin(t)**2"  # > t on (0, 0.5] only: it acts later
    out = tmp_path / "o"
    res = run_inproc(["simulate", str(write(tmp_path, d)), "--no-plots", "--no-faults",
                      "--step", "0.01", "--out", str(out)], capsys)  # fmt: skip
    assert_clean(res, {0, 3})
    warn = [ln for ln in res.err.splitlines() if "warning" in ln and "delay" in ln]
    assert len(warn) == 1 and "followers[1].delay" in warn[0], res.err
    assert "followers[2]" not in warn[0] and "initial history" in warn[0]


def test_the_last_step_ends_at_t_end(tmp_path, capsys):
    out = tmp_path / "o"
    res = run_inproc(["simulate", "repaired", "--step", "0.7", "--t-end", "1", "--no-plots",
                      "--no-faults", "--out", str(out)], capsys)  # fmt: skip
    assert_clean(res, {0, 3})  # h = 0.5 is far too coarse: it may blow up, never after t_end
    assert "step 0.7 shortened: 2 equal steps end at t_end" in res.out
    with np.load(out / "trajectory.npz") as z:
        t = z["t"]
    assert t[-1] <= 1.0 and np.allclose(np.diff(t), 0.5)
    times = [float(x) for x in re.findall(r"at t = ([0-9.e+-]+) s", res.err)]
    assert all(x <= 1.0 for x in times)


def test_a_matrix_entry_near_overflow_is_refused_naming_it(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    d["followers"][0]["A"][0][1] = 1e308  # every product in the check overflowed to inf
    res = run_inproc(["check", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, "followers[0].A[0][1]")
    assert "1e+308" in res.err and "hold" not in res.out + res.err


# ----------------------------------------------------------------------------- 13. tune files
def _nan_gain(d: dict) -> str:
    text = json.dumps(d)
    return text.replace(json.dumps(d["gains"]["baselines.pid.kp"]), "[NaN, 1.0, 1.0]")


@pytest.mark.parametrize(
    ("edit", "slot", "says"),
    [
        (lambda d: d.__setitem__("tuning_seeds", ["0", "1"]), "pid", "tuning_seeds[0]"),
        (lambda d: d["tuning_seeds"].append(1003), "pid", "evaluation seeds"),
        (_nan_gain, "pid", "NaN"),
        (lambda d: d["gains"]["baselines.pid.kd"].pop(), "pid", "gains.baselines.pid.kd"),
        (lambda d: "[" * 100_000 + "]" * 100_000, "pid", "nested"),
        (lambda d: " " * (2 << 20), "pid", "MiB"),
        (None, "symbolic", "controller"),  # a PID file in the proposed law's slot
    ],
    ids=["string-seeds", "evaluation-seed", "nan-gain", "short-gains", "deep", "huge", "slot"],
)
def test_tune_files_are_validated_before_any_simulation(tmp_path, capsys, edit, slot, says):
    from fodesign.compare.fair import shipped_files

    tuned = tmp_path / "tuned"
    tuned.mkdir()
    for (sc, ctrl), path in shipped_files(["repaired", "moving"]).items():
        (tuned / f"{sc}-{ctrl}.json").write_bytes(Path(path).read_bytes())
    pid = json.loads((tuned / "repaired-pid.json").read_text())
    text = edit(pid) if edit is not None else None
    bad = tuned / f"repaired-{slot}.json"
    bad.write_text(text if isinstance(text, str) else json.dumps(pid))
    before, out = snapshot(tuned), tmp_path / "out"
    res = run_inproc(["report", "repaired", "--quick", "--tuned", str(tuned), "--out", str(out),
                      "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, "--tuned")
    assert bad.name in res.err and says in res.err, res.err
    assert res.seconds < 30, "refused before any simulation"
    assert not out.exists() and snapshot(tuned) == before


# ----------------------------------------------------------------------------- 12. the caches
def _replace(path: Path, data: bytes) -> None:
    # a new file renamed over the old: this process has the old one mapped (run_inproc loaded
    # it), and truncating a mapped library in place is a SIGBUS here when a page is next read
    tmp = path.with_name(path.name + ".damaged")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _damage(libs: list[Path]) -> None:
    """The first library replaced by a foreign ELF (another cached library, or with one only a
    Python extension: it loads, but has none of the expected symbols), the second (if any) by
    random bytes, a third (if any) emptied."""
    import _ctypes

    _replace(libs[0], (libs[-1] if len(libs) > 1 else Path(_ctypes.__file__)).read_bytes())
    if len(libs) > 1:
        _replace(libs[1], np.random.default_rng(0).bytes(4096))
    if len(libs) > 2:
        _replace(libs[2], b"")


@pytest.mark.parametrize(
    ("extra", "under"),
    [(["--history", "soe", "--engine", "c"], "fde"), (["--controller", "c"], "codegen")],
    ids=["solver-loop", "codegen-controllers"],
)
def test_a_damaged_cached_library_is_rebuilt(tmp_path, capsys, monkeypatch, extra, under):
    from fodesign.compiler import verified_library
    from fodesign.fde import compiled_build

    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))  # what run_limited uses
    monkeypatch.setattr(compiled_build, "_LOADED", {})  # build into this cache, not from memory
    cmd = ["simulate", "repaired", "--t-end", "0.02", "--no-plots", *extra]
    assert run_inproc([*cmd, "--out", str(tmp_path / "warm")], capsys).code == 0
    libs = sorted((tmp_path / "cache" / under).rglob("*.so"))
    # the solver's loop emits the controls itself (one library), codegen builds several
    assert len(libs) >= (1 if under == "fde" else 2) and all(verified_library(p) for p in libs)
    _damage(libs)
    assert not any(verified_library(p) for p in libs[:2])
    res = run_limited([*cmd, "--out", str(tmp_path / "again")], tmp_path)  # a fresh dlopen
    assert_clean(res, 0)
    assert all(verified_library(p) for p in libs), "every damaged library rebuilt"
    assert (tmp_path / "again" / "trajectory.npz").is_file()


def test_a_compiler_command_that_is_not_shell_syntax_names_cc(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CC", "gcc '")
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))
    out = tmp_path / "out"
    res = run_inproc(["simulate", "repaired", "--t-end", "0.02", "--no-plots", "--history", "soe",
                      "--out", str(out)], capsys)  # fmt: skip
    assert_clean(res, 2, "CC")
    assert "gcc '" in res.err and listing(out) == []


# ----------------------------------------------------------------------------- 11, 17. names
def test_tune_on_a_scenario_whose_faults_never_clear(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    for f in d["followers"]:
        for w in f.get("faults", []):
            w.pop("end", None)  # valid: the fault never clears
    out = tmp_path / "t.json"
    res = run_inproc(["tune", str(write(tmp_path, d)), "--controller", "type1", "--budget", "3",
                      "--tuning-seeds", "1", "--horizon", "0.02", "--step", "0.002",
                      "--workers", "1", "--out", str(out), "-q"], capsys)  # fmt: skip
    assert_clean(res, 0)
    assert "unknown path" not in res.err and json.loads(out.read_text())["gains"]


@pytest.mark.parametrize(
    ("report", "field", "says"),
    [
        ({"fair": ["repaired", "nosuch"]}, "report.fair[1]", "'nosuch'"),
        ({"fair": ["repaired", "{broken}"]}, "report.fair[1]", "followers[0].A"),
        ({"companions": ["nosuch"]}, "report.companions[0]", "'nosuch'"),
    ],
    ids=["fair-unknown", "fair-broken-file", "companion-unknown"],
)
def test_a_broken_fair_or_companion_entry_fails_before_any_run(tmp_path, capsys, report, field,
                                                               says):  # fmt: skip
    from tests.hostile.test_hostile import base

    bad = base()
    bad["followers"][0]["A"] = [[1, 2], [3, 4]]
    broken = write(tmp_path, bad, "broken.yaml")
    d = base()
    d["report"] = {k: [str(broken) if v == "{broken}" else v for v in vs]
                   for k, vs in report.items()}  # fmt: skip
    out = tmp_path / "out"
    res = run_inproc(["report", str(write(tmp_path, d)), "--quick", "--retune", "--out",
                      str(out), "-q"], capsys)  # fmt: skip
    assert_clean(res, 2, field)
    assert says in res.err and "base:" not in res.err
    assert res.seconds < 30 and not out.exists()


def test_a_number_just_outside_its_range_is_echoed_with_its_digits(tmp_path, capsys):
    from tests.hostile.test_hostile import base

    d = base()
    d["order"] = 1.0000001
    res = run_inproc(["check", str(write(tmp_path, d))], capsys)
    assert_clean(res, 2, "order")
    assert "got 1.0000001" in res.err


# ----------------------------------------------------------------------------- 18. feedback
def test_an_ill_conditioned_controllable_pair_gets_a_confirmed_k():
    from lmi import fo_state_feedback

    a, b = np.diag([1.0, 1.1, 1.2, 1.3]), np.ones((4, 1))  # cond(ctrb) = 2.2e4
    res = fo_state_feedback(a, b, 0.85)
    assert res.ok and res.feasible and res.method == "place_poles"
    lam = np.linalg.eigvals(a + b @ res.K)  # confirmed here, independently of the result
    assert np.all(np.abs(np.angle(lam)) > 0.85 * np.pi / 2)
    assert res.gain_norm == pytest.approx(np.linalg.norm(res.K, 2)) and res.lmi_max_eig < 0


def test_a_pair_beyond_confirmation_says_ill_conditioned_with_the_gain():
    from lmi import fo_state_feedback

    a, b = np.diag([1.0, 1.05, 1.1, 1.15, 1.2]), np.ones((5, 1))  # cond(ctrb) = 3.6e6
    res = fo_state_feedback(a, b, 0.85)
    assert not res.ok and res.feasible is None and res.witness is None
    assert any("ill-conditioned: K exists" in r and "|K| ~" in r for r in res.reasons)


def test_a_large_a_with_b_identity_is_never_uncontrollable():
    from lmi import fo_state_feedback

    a = np.array([[0.0, 1e12, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, -5.0]])
    res = fo_state_feedback(a, np.eye(3), 0.85)  # PBH on [A, B] scaled as one said 'no K'
    assert res.witness is None and res.feasible is not False
    if res.ok:
        lam = np.linalg.eigvals(a + res.K)
        assert np.all(np.abs(np.angle(lam)) > 0.85 * np.pi / 2)


# ----------------------------------------------------------------------------- 10. schedulers
@pytest.mark.parametrize(
    "cmd",
    [
        ["tune", "repaired", "--controller", "pid", "--budget", "3", "--horizon", "0.02",
         "--step", "0.002", "--out", "{out}/t.json", "-q"],
        ["report", "repaired", "--quick", "--out", "{out}", "-q"],
    ],
    ids=["tune", "report"],
)  # fmt: skip
def test_every_scheduler_command_waits_at_most_its_worker_timeout(tmp_path, capsys, cmd):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        res = run_inproc([a.format(out=out) for a in cmd] + ["--scheduler",
                         cluster.scheduler_address, "--worker-timeout", "1"], capsys)  # fmt: skip
    assert_clean(res, 2, "--scheduler")
    assert "--worker-timeout" in res.err and res.seconds < 30
    assert listing(out) == []


def _yaml_nodes(text: str) -> int:
    count, stack = 0, [yaml.compose(text)]
    while stack:
        node = stack.pop()
        count += 1
        if isinstance(node, yaml.MappingNode):
            stack.extend(x for pair in node.value for x in pair)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend(node.value)
    return count


def test_every_file_scenario_scale_writes_is_one_its_loaders_read(capsys):
    """1500 followers (101 499 nodes) were refused by the 100 000-node bound: the largest scale
    (MAX_FOLLOWERS), extrapolated from two small ones, fits the node and size bounds."""
    from fodesign.atomic import MAX_INPUT_BYTES
    from fodesign.scenario.safe_yaml import MAX_YAML_NODES
    from fodesign.scenario.synthetic import MAX_FOLLOWERS

    texts = {}
    for q in (10, 30):
        res = run_inproc(["scenario", "scale", "repaired", "--followers", str(q)], capsys)
        assert_clean(res, 0)
        texts[q] = res.out
    nodes = {q: _yaml_nodes(t) for q, t in texts.items()}
    size = {q: len(t.encode()) for q, t in texts.items()}

    def at_most(v: dict) -> float:  # linear in the followers (each adds its block and edges)
        return v[30] + (v[30] - v[10]) / 20 * (MAX_FOLLOWERS - 30)

    assert at_most(nodes) <= MAX_YAML_NODES and at_most(size) <= MAX_INPUT_BYTES


@pytest.fixture(scope="module")
def wide_run():
    """A 20-follower network (more than MAX_LINES agents), 10 steps."""
    from fodesign.scenario.synthetic import scaled_scenario
    from fodesign.simulation import simulate

    return simulate(scaled_scenario(20, seed=0, base="repaired"), t_end=0.01, faults=False)


def _legend_labels(fig) -> list[str]:
    out = []
    for ax in fig.axes:
        if ax.get_legend() is not None:
            out += [t.get_text() for t in ax.get_legend().get_texts()]
    return out


def test_plots_of_a_large_network_aggregate(wide_run):
    from fodesign.report.figures import (
        MAX_LINES,
        plot_adaptive_gains,
        plot_controls,
        plot_follower_states,
    )

    names = wide_run.layout.follower_names
    assert len(names) > MAX_LINES
    for fig in (plot_follower_states(wide_run, 0), plot_controls(wide_run),
                plot_adaptive_gains(wide_run)):  # fmt: skip
        labels = _legend_labels(fig)
        assert "median" in labels and len(labels) <= 10, labels
        assert names[0] in labels and names[-1] in labels
        lines = sum(len(ax.get_lines()) for ax in fig.axes)
        assert lines <= 8 * len(fig.axes), "no line per follower"


def test_plots_of_a_small_network_name_every_follower():
    from fodesign.report.figures import plot_follower_states
    from fodesign.scenario import load_scenario
    from fodesign.simulation import simulate

    run = simulate(load_scenario("repaired"), t_end=0.01, faults=False)
    labels = _legend_labels(plot_follower_states(run, 0))
    assert all(nm in labels for nm in run.layout.follower_names) and "median" not in labels


# ----------------------------------------------------------------------------- 10. check text
@pytest.fixture(scope="module")
def wide_check():
    """``run_check`` of a 13-follower network (more than MAX_LISTED), SDP parts included."""
    import lmi
    from fodesign.check import compute, run_check
    from fodesign.scenario.synthetic import scaled_scenario

    bound = lmi.lipschitz_bound
    compute._lipschitz.cache_clear()
    sc = scaled_scenario(13, seed=0, base="repaired")
    _WIDE.update(scenario=sc, calls=[])
    lmi.lipschitz_bound = lambda *a, **k: _WIDE["calls"].append(a) or bound(*a, **k)  # counted
    try:
        return run_check(sc)
    finally:
        lmi.lipschitz_bound = bound


_WIDE: dict = {}  # what wide_check saw: its scenario and the lipschitz_bound calls


def _said(lines: list[str], prefix: str) -> int:
    """How many verdict lines a folded ``prefix`` line stands for (itself and 'k more')."""
    n = 0
    for ln in lines:
        if ln.startswith(f"  {prefix}: "):
            more = re.search(r"\(and (\d+) more like it", ln)
            n += 1 + (int(more.group(1)) if more else 0)
    return n


def test_check_of_a_large_network_aggregates_its_text(tmp_path, capsys, monkeypatch, wide_check):
    """A 1000-follower check printed 6614 lines: above MAX_LISTED followers one line per
    quantity (quantiles, the worst by name), the verdict's repeats folded; --json keeps all."""
    import fodesign.check as check
    from fodesign.check.text import MAX_LISTED

    res = wide_check
    names = [f.name for f in res.followers]
    assert len(names) > MAX_LISTED
    monkeypatch.setattr(check, "run_check", lambda scenario, sdp=True: res)  # computed once
    out = tmp_path / "c.json"
    got = run_inproc(["check", "repaired", "--json", str(out)], capsys)
    assert_clean(got, {0, 1})
    lines = got.out.splitlines()
    assert len(lines) < 45 and not any(re.match(r"  F\d+: rho1", ln) for ln in lines)
    assert sorted(json.loads(out.read_text())["conditions"]) == sorted(names)  # every follower
    # the numbers are the followers': the largest rho1 and its holders, the count that holds
    rho1 = {f.name: f.rho1.upper for f in res.followers}
    line = next(ln for ln in lines if ln.startswith("  rho1: "))
    assert f"max {max(rho1.values()):.4g}" in line
    top = re.search(r"largest (\S+) ", line).group(1)
    assert rho1[top] == max(rho1.values())
    held = sum(f.conditions.ok for f in res.followers if f.conditions is not None)
    assert f"hold for {held} (of {len(names)} followers)" in got.out
    # every warning is said once or counted in a folded line; fewer lines than warnings
    warns = [ln for ln in lines if ln.startswith("  warning: ")]
    assert _said(lines, "warning") == len(res.verdict.warnings) > 2 * len(warns)


def test_check_text_lists_each_follower_up_to_the_threshold(wide_check):
    from dataclasses import replace

    from fodesign.check import format_check
    from fodesign.check.result import Verdict

    names = [f.name for f in wide_check.followers]
    full = format_check(wide_check, max_listed=len(names)).splitlines()
    assert all(any(ln.startswith(f"  {n}: rho1 <= ") for ln in full) for n in names)
    assert len([ln for ln in full if ln.startswith("  warning: ")]) == len(
        wide_check.verdict.warnings)  # fmt: skip
    # failures fold as warnings do, naming the followers beyond the first
    fails = tuple(f"{n}: conditions (19) 19a fail" for n in names[:5]) + ("FOU: lower > upper",)
    bad = replace(wide_check, verdict=Verdict(fails, ()))
    text = format_check(bad, max_listed=3).splitlines()
    folded = [ln for ln in text if ln.startswith("  fail: ")]
    assert len(folded) == 2 and _said(text, "fail") == len(fails)
    assert folded[0].startswith(f"  fail: {names[0]}: conditions") and names[1] in folded[0]


def test_check_bounds_each_distinct_term_once(wide_check):
    """A 1000-follower check spent 60 % of its time bounding the same five models' terms again
    for every follower: each distinct (terms, box) is bounded once, and every follower's bound
    is the one a direct call on its own terms gives."""
    import sympy as sp

    import lmi
    from fodesign.scenario.expr import state_symbols, t

    calls = _WIDE["calls"]
    distinct = {(tuple(a[0]), tuple(a[2])) for a in calls}
    assert len(calls) == len(distinct) < 2 * len(wide_check.followers)
    sc = _WIDE["scenario"]
    box = [tuple(map(float, row)) for row in sc.state_box]
    zero = (sp.Integer(0),) * sc.n_state
    for i in (0, len(sc.followers) - 1, 7):
        parts = {q.constant: q for q in sc.followers[i].plant.lipschitz_parts()}
        exprs = parts["rho1"].expressions if "rho1" in parts else zero
        direct = lmi.lipschitz_bound(exprs, state_symbols("s", sc.n_state), box,
                                     params={t: wide_check.t_range})  # fmt: skip
        assert direct == wide_check.followers[i].rho1
