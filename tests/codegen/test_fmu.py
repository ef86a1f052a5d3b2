"""The embedded controllers as FMI 2.0 Co-Simulation FMUs (``fodesign codegen --fmu``): FMPy's
validator, back-to-back against the embedded C library on recorded closed-loop inputs, the
FMU state, refused steps and the CLI's bad input."""

from __future__ import annotations

import contextlib
import ctypes
import io
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import fodesign
from codegen.embedded import write_embedded
from codegen.fmu import FMI_HEADERS
from codegen.generate import symbol_prefix
from fodesign.cli import main as cli_main
from fodesign.errors import ScenarioError
from fodesign.symbolic import build_network, in_neighbors
from fodesign.symbolic.assembly import initial_adaptive
from tests.codegen.support import OK, load_embedded, make, max_rel_diff

fmpy = pytest.importorskip("fmpy", reason="fmpy is a test dependency (pip install -e .[test])")
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

#: Steps of the back-to-back comparison (2 s of `repaired` at its 1 ms step).
T_END = 2.0


@pytest.fixture(scope="module")
def repaired():
    return fodesign.load_scenario("repaired")


def _write(sc, out):
    return write_embedded(sc, out, example_steps=10, bench_repeats=50, fmu=True)


@pytest.fixture(scope="module")
def repaired_fmus(repaired, tmp_path_factory, c_compiler):
    """`repaired`'s package with FMUs, and its embedded library built by its Makefile."""
    if shutil.which("make") is None:
        pytest.skip("make not installed (apt-get install -y build-essential)")
    out = tmp_path_factory.mktemp("fmu-repaired")
    pkg = _write(repaired, out)
    r = make(out, f"lib{pkg.name}.so")
    assert r.returncode == 0 and r.stderr.strip() == "", r.stdout + r.stderr
    _, ctrls = load_embedded(pkg, repaired)
    return pkg, ctrls


@pytest.fixture(scope="module")
def paper_fmus(paper, tmp_path_factory, c_compiler):
    """`fodesign codegen paper --out DIR --fmu`: the directory and what it printed."""
    out = tmp_path_factory.mktemp("fmu-paper") / "pkg"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert cli_main(["codegen", "paper", "--out", str(out), "--fmu"]) == 0
    return out, printed.getvalue()


@pytest.fixture(scope="module")
def recording(repaired):
    """A short `repaired` closed loop (the simulator's symbolic controller), 1 ms steps."""
    traj = fodesign.simulate(repaired, t_end=T_END)
    assert traj.blowup is None
    return traj


class Logged:
    """FMI callbacks whose logger keeps the messages (FMPy's varargs proxy formats them)."""

    def __init__(self) -> None:
        from fmpy import calloc, free
        from fmpy.logging import addLoggerProxy

        self.messages: list[tuple[int, str, str]] = []

        def log(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self._log = fmi2CallbackLoggerTYPE(log)  # kept alive with the callbacks
        self.callbacks.logger = self._log
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self.callbacks))


class Fmu:
    """One FMU instance driven through FMPy's FMI 2.0 Co-Simulation API."""

    def __init__(self, fmu, unzipdir: Path, name: str = "ctrl") -> None:
        self.md = read_model_description(str(unzipdir))
        self.log = Logged()
        self.slave = FMU2Slave(guid=self.md.guid, unzipDirectory=str(unzipdir),
                               modelIdentifier=self.md.coSimulation.modelIdentifier,
                               instanceName=name)  # fmt: skip
        self.slave.instantiate(callbacks=self.log.callbacks)
        self.vr = {c: fmu.references(c) for c in ("input", "output", "parameter")}
        self.t = 0.0

    def start(self, params: dict[int, float] | None = None) -> None:
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        if params:
            self.slave.setReal(list(params), list(params.values()))
        self.slave.exitInitializationMode()
        self.t = 0.0

    def step(self, inputs: np.ndarray, h: float) -> np.ndarray:
        self.slave.setReal(self.vr["input"], [float(x) for x in inputs])
        self.slave.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h
        return np.array(self.slave.getReal(self.vr["output"]))

    def outputs(self) -> np.ndarray:
        return np.array(self.slave.getReal(self.vr["output"]))

    def close(self) -> None:
        self.slave.terminate()
        self.slave.freeInstance()


def _unzip(fmu, tmp_path: Path) -> Path:
    return Path(extract(str(fmu.path), unzipdir=str(tmp_path / fmu.model_identifier)))


def _recorded_inputs(sc, traj, i: int) -> np.ndarray:
    """Follower ``i``'s step inputs at every saved time: own state, neighbours' observers,
    leaders (the order of ``P inputs`` and of the FMU's input value references)."""
    lay = build_network(sc).layout
    nb = in_neighbors(sc, i)
    cols = [traj.y[:, lay.plant(i)]]
    cols += [traj.y[:, lay.observer(j)] for j in nb.followers]
    cols += [traj.y[:, lay.leader(m)] for m in nb.leaders]
    return np.concatenate(cols, axis=1)


def _drive_library(c, inputs: np.ndarray, h: float, nb_len: int) -> np.ndarray:
    """The embedded library on the same inputs: ``[u, obs]`` after every step."""
    n = c.n
    assert c.init() == OK
    out = np.empty((len(inputs), 2 * n))
    for k, row in enumerate(inputs):
        c.set_inputs(row[:n], row[n : n + nb_len], row[n + nb_len :])
        assert c.step(h) == OK
        out[k] = c.outputs
    return out


# ----------------------------------------------------------------------------- the files


@pytest.mark.parametrize("which", ["paper", "repaired"])
def test_validate_fmu_reports_no_problem_for_every_follower(which, request):
    sc = fodesign.load_scenario(which)
    if which == "paper":  # written by the CLI
        directory, _ = request.getfixturevalue("paper_fmus")
    else:  # written by write_embedded
        pkg, _ = request.getfixturevalue("repaired_fmus")
        directory = pkg.directory
        assert [m.follower for m in pkg.fmus] == [f.name for f in sc.followers]
        assert [m.path for m in pkg.fmus] == [directory / "fmu" / f"{f.name}.fmu"
                                              for f in sc.followers]  # fmt: skip
    assert sorted(p.name for p in (directory / "fmu").iterdir()) == sorted(
        f"{f.name}.fmu" for f in sc.followers
    )
    guids = set()
    for i, f in enumerate(sc.followers):
        path = directory / "fmu" / f"{f.name}.fmu"
        assert validate_fmu(str(path)) == []
        prefix = symbol_prefix(sc, i)
        model_id = prefix.rstrip("_")
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            assert f"binaries/linux64/{model_id}.so" in names
            assert "modelDescription.xml" in names
            # no second copy of the law: the package's own law and step layer, byte for byte
            for src in ("law.c", "law.h", "sizes.h", "step.c", "step.h"):
                name = f"{prefix}{src}"
                assert zf.read(f"sources/{name}") == (directory / name).read_bytes()
        md = read_model_description(str(path))
        assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == model_id
        assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
        assert float(md.defaultExperiment.stepSize) == sc.simulation.step  # DT_MIN
        guids.add(md.guid)
    assert len(guids) == len(sc.followers)  # one GUID per controller


def test_fmi_headers_are_fmpys_own(repaired_fmus):
    c_code = Path(fmpy.__file__).parent / "c-code"
    pkg, _ = repaired_fmus
    with zipfile.ZipFile(pkg.fmus[0].path) as zf:
        for name in FMI_HEADERS:
            assert zf.read(f"sources/{name}") == (c_code / name).read_bytes(), name


def test_variables_are_named_after_agents_with_the_scenario_start_values(repaired, repaired_fmus,
                                                                         tmp_path):  # fmt: skip
    pkg, _ = repaired_fmus
    n = repaired.n_state
    adaptive = initial_adaptive(repaired)
    for m, f in zip(pkg.fmus, pkg.followers, strict=True):
        nb = in_neighbors(repaired, f.index)
        md = read_model_description(str(m.path))
        by = {c: [v for v in md.modelVariables if v.causality == c]
              for c in ("input", "output", "parameter")}  # fmt: skip
        comp = [f"[{k + 1}]" for k in range(n)]
        want_in = [f"s{c}" for c in comp]
        want_in += [f"obs_{repaired.followers[j].name}{c}" for j in nb.followers for c in comp]
        want_in += [f"{repaired.leaders[q].name}{c}" for q in nb.leaders for c in comp]
        assert [v.name for v in by["input"]] == want_in
        assert [v.name for v in by["output"]] == [f"u{c}" for c in comp] + \
            [f"obs_{f.name}{c}" for c in comp]  # fmt: skip
        starts = [float(v.start) for v in by["input"]]
        want = list(repaired.followers[f.index].initial)
        for j in nb.followers:
            want += list(repaired.followers[j].observer_initial)
        for q in nb.leaders:
            want += list(repaired.leaders[q].initial)
        assert starts == want
        # parameters: the scenario's initial controller states, as the C's defaults
        p_start = [float(v.start) for v in by["parameter"]]
        init = list(repaired.followers[f.index].observer_initial) + list(adaptive[f.index])
        assert p_start == init
        fmu = Fmu(m, _unzip(m, tmp_path))
        try:
            assert fmu.slave.getReal(fmu.vr["parameter"]) == init
            assert fmu.slave.getReal(fmu.vr["input"]) == want
            consts = {v.name: v.valueReference for v in md.modelVariables
                      if v.variability == "constant"}  # fmt: skip
            assert fmu.slave.getReal([consts["DT_MIN"], consts["HORIZON"]]) == \
                [pkg.dt_min, pkg.horizon]  # fmt: skip
        finally:
            fmu.close()


# ----------------------------------------------------------------------------- back to back


def test_back_to_back_with_the_embedded_library(repaired, repaired_fmus, recording, tmp_path):
    """Every follower's FMU (FMPy, instantiate/doStep) and the embedded library (ctypes) on the
    inputs recorded from a `repaired` run: the same u and observer after every step."""
    pkg, ctrls = repaired_fmus
    h = pkg.dt_min
    steps = len(recording.t) - 1
    assert steps >= 2000 and np.allclose(np.diff(recording.t), h)
    worst = 0.0
    for m, f, c in zip(pkg.fmus, pkg.followers, ctrls, strict=True):
        inputs = _recorded_inputs(repaired, recording, f.index)[:steps]
        lib = _drive_library(c, inputs, h, c.n_nb)
        fmu = Fmu(m, _unzip(m, tmp_path))
        try:
            fmu.start()
            got = np.array([fmu.step(row, h) for row in inputs])
        finally:
            fmu.close()
        assert got.shape == lib.shape == (steps, 2 * repaired.n_state)
        assert np.ptp(lib[:, : c.n], axis=0).min() > 0  # u moves: a real comparison
        worst = max(worst, max_rel_diff(got, lib))
        # the library follows the simulator's observer it was fed (the same law), so the
        # comparison is against a meaningful trajectory, not two copies of garbage
        lay = build_network(repaired).layout
        sim_obs = recording.y[1 : steps + 1, lay.observer(f.index)]
        assert np.max(np.abs(lib[:, c.n :] - sim_obs)) < 0.1 * np.max(np.abs(sim_obs))
    assert worst <= 1e-12, worst


def test_simulate_fmu_with_an_input_table_as_in_the_readme(repaired, repaired_fmus, recording):
    """The README's FMPy example: ``simulate_fmu`` with the recorded inputs as a table."""
    pkg, ctrls = repaired_fmus
    m, f, c = pkg.fmus[0], pkg.followers[0], ctrls[0]
    h, steps = pkg.dt_min, len(recording.t) - 1
    inputs = _recorded_inputs(repaired, recording, f.index)
    md = read_model_description(str(m.path))
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    table = np.zeros(steps + 1, dtype=[("time", float)] + [(nm, float) for nm in names])
    table["time"] = np.arange(steps + 1) * h  # FMPy's communication points, exactly
    for k, nm in enumerate(names):
        table[nm] = inputs[:, k]
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    # output_interval, not step_size, is the communication step of a Co-Simulation FMU (left
    # out, FMPy doubles stepSize until there are at most 1000 steps)
    res = fmpy.simulate_fmu(str(m.path), start_time=0.0, stop_time=steps * h, output_interval=h,
                            input=table, output=outs)  # fmt: skip
    lib = _drive_library(c, inputs[:steps], h, c.n_nb)
    # row 0 is the start (u = 0, obs = obs0); row k + 1 the outputs of step k
    got = np.column_stack([res[nm] for nm in outs])
    assert len(got) == steps + 1
    assert np.all(got[0, : c.n] == 0.0)
    assert list(got[0, c.n :]) == list(repaired.followers[f.index].observer_initial)
    # FMPy interpolates the table linearly even at its own nodes, which rounds the inputs by
    # an ulp now and then: equal to 1e-12 of each output's range (instantiate/doStep, above,
    # is exact)
    scale = np.max(np.abs(lib), axis=0)
    assert np.max(np.abs(got[1:] - lib) / scale) <= 1e-12


# ----------------------------------------------------------------------------- state, errors


def test_fmu_state_get_set_serialise_and_reset(repaired, repaired_fmus, recording, tmp_path):
    pkg, _ = repaired_fmus
    m, f = pkg.fmus[4], pkg.followers[4]
    h = pkg.dt_min
    inputs = _recorded_inputs(repaired, recording, f.index)[:300]
    unzipped = _unzip(m, tmp_path)
    fmu = Fmu(m, unzipped, "a")
    other = Fmu(m, unzipped, "b")
    try:
        fmu.start()
        first = np.array([fmu.step(row, h) for row in inputs[:100]])
        state = fmu.slave.getFMUstate()
        blob = fmu.slave.serializeFMUstate(state)
        ahead = np.array([fmu.step(row, h) for row in inputs[100:]])
        fmu.slave.setFMUstate(state)
        fmu.t = 100 * h
        again = np.array([fmu.step(row, h) for row in inputs[100:]])
        assert np.array_equal(again, ahead)
        # another instance, from the serialised bytes: its own pointers, the same run
        other.start()
        other.step(inputs[0], h)  # somewhere else first
        restored = other.slave.deSerializeFMUstate(blob)
        other.slave.setFMUstate(restored)
        other.t = 100 * h
        there = np.array([other.step(row, h) for row in inputs[100:]])
        assert np.array_equal(there, ahead)
        fmu.slave.freeFMUstate(state)
        other.slave.freeFMUstate(restored)
        with pytest.raises(FMICallException):
            other.slave.deSerializeFMUstate(blob[:-1])
        # reset: as instantiated (start values), then the same first steps
        fmu.slave.reset()
        fmu.start()
        assert np.array_equal(np.array([fmu.step(row, h) for row in inputs[:100]]), first)
    finally:
        fmu.close()
        other.close()


def test_a_step_below_dt_min_is_an_error_with_the_status_logged_and_state_kept(
    repaired, repaired_fmus, recording, tmp_path
):
    pkg, ctrls = repaired_fmus
    m, f, c = pkg.fmus[1], pkg.followers[1], ctrls[1]
    h = pkg.dt_min
    inputs = _recorded_inputs(repaired, recording, f.index)[:60]
    lib = _drive_library(c, inputs, h, c.n_nb)
    fmu = Fmu(m, _unzip(m, tmp_path))
    try:
        fmu.start()
        got = [fmu.step(row, h) for row in inputs[:30]]
        before = fmu.outputs()
        fmu.slave.setReal(fmu.vr["input"], [float(x) for x in inputs[30]])
        state = fmu.slave.serializeFMUstate(fmu.slave.getFMUstate())  # every byte of it
        with pytest.raises(FMICallException) as err:
            fmu.slave.doStep(currentCommunicationPoint=fmu.t, communicationStepSize=h / 2)
        assert err.value.status == 3  # fmi2Error
        status, category, message = fmu.log.messages[-1]
        assert status == 3 and category == "logStatusError"
        assert f"{f.macro}_EDT" in message and "DT_MIN" in message and "unchanged" in message
        assert np.array_equal(fmu.outputs(), before)
        assert fmu.slave.serializeFMUstate(fmu.slave.getFMUstate()) == state
        # a communication point other than the FMU's time is refused the same way
        with pytest.raises(FMICallException):
            fmu.slave.doStep(currentCommunicationPoint=fmu.t + h, communicationStepSize=h)
        assert "currentCommunicationPoint" in fmu.log.messages[-1][2]
        # outputs are not settable; the run goes on as if nothing had been asked
        with pytest.raises(FMICallException):
            fmu.slave.setReal(fmu.vr["output"][:1], [1.0])
        got += [fmu.step(row, h) for row in inputs[30:]]
        assert max_rel_diff(np.array(got), lib) == 0.0
    finally:
        fmu.close()


def test_parameters_set_the_initial_controller_states(repaired, repaired_fmus, recording,
                                                      tmp_path):  # fmt: skip
    """``beta0`` set before initialization: the same run as the library's init(params)."""
    pkg, ctrls = repaired_fmus
    m, f, c = pkg.fmus[0], pkg.followers[0], ctrls[0]
    h = pkg.dt_min
    inputs = _recorded_inputs(repaired, recording, f.index)[:50]
    vr_beta = next(v.value_reference for v in m.variables if v.name == "beta0")
    params = c.default_params()
    params[c.n] = 2.5 * params[c.n] + 1.0  # beta
    assert c.init(params) == OK
    lib = []
    for row in inputs:
        c.set_inputs(row[: c.n], row[c.n : c.n + c.n_nb], row[c.n + c.n_nb :])
        assert c.step(h) == OK
        lib.append(c.outputs.copy())
    default = _drive_library(c, inputs, h, c.n_nb)
    fmu = Fmu(m, _unzip(m, tmp_path))
    try:
        fmu.start({vr_beta: float(params[c.n])})
        got = np.array([fmu.step(row, h) for row in inputs])
        with pytest.raises(FMICallException):  # fixed: not after initialization
            fmu.slave.setReal([vr_beta], [1.0])
    finally:
        fmu.close()
    assert max_rel_diff(got, np.array(lib)) == 0.0
    assert not np.array_equal(got, default)


def test_the_sources_rebuild_the_fmu(repaired, repaired_fmus, recording, tmp_path, c_compiler):
    """A source-code FMU: the files modelDescription.xml lists build a binary that runs the
    same as the shipped one."""
    pkg, _ = repaired_fmus
    m, f = pkg.fmus[2], pkg.followers[2]
    h = pkg.dt_min
    inputs = _recorded_inputs(repaired, recording, f.index)[:100]
    shipped = _unzip(m, tmp_path / "shipped")
    rebuilt = _unzip(m, tmp_path / "rebuilt")
    md = read_model_description(str(rebuilt))
    files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert files == [f"{f.prefix}law.c", f"{f.prefix}step.c", f"{f.prefix}fmu.c"]
    lib = rebuilt / "binaries" / "linux64" / f"{m.model_identifier}.so"
    lib.unlink()
    src = rebuilt / "sources"
    r = subprocess.run([*c_compiler, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
                        "-pedantic", "-fPIC", "-shared", f"-I{src}",
                        *(str(src / s) for s in files), "-o", str(lib), "-lm"],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0 and r.stderr == "", r.stderr
    runs = []
    for d in (shipped, rebuilt):
        fmu = Fmu(m, d)
        try:
            fmu.start()
            runs.append(np.array([fmu.step(row, h) for row in inputs]))
        finally:
            fmu.close()
    assert np.array_equal(runs[0], runs[1])


# ----------------------------------------------------------------------------- closed loop


#: Horizon of the closed loop through the FMUs (test_sil's for `repaired`).
LOOP_T_END = 1.0


def test_fmu_controller_evaluates_the_symbolic_law_at_any_states(repaired, repaired_fmus):
    """The adapter's reset-initialise-step cycle gives u and every rate of the law at states
    it sets: random states (projection (16)-(17) active for many), against CasADi."""
    from codegen.cosim import FmuController
    from fodesign.symbolic import follower_controller
    from tests.codegen.support import casadi_batch, random_inputs

    pkg, _ = repaired_fmus
    rng = np.random.default_rng(23)
    count = 150
    for m, f in zip(pkg.fmus, pkg.followers, strict=True):
        ctrl = FmuController(repaired, f.index, m.path)
        try:
            inputs, active = random_inputs(repaired, f.index, rng, count)
            assert active.any(axis=1).all()  # both projections active somewhere
            want = casadi_batch(follower_controller(repaired, f.index), inputs, count)
            got = [ctrl(**{k: v[:, c] for k, v in inputs.items()}) for c in range(count)]
            assert ctrl.evaluations == count and ctrl.last_error is None
            for name in want:
                mine = np.array([g[name] for g in got]).T
                assert mine.shape == want[name].shape
                assert max_rel_diff(mine, want[name]) <= 1e-12, (f.name, name)
            # a non-finite state is refused by the FMU: NaN (a blow-up for the simulator)
            bad = {k: v[:, 0].copy() for k, v in inputs.items()}
            bad["beta"][0] = np.inf
            assert np.isnan(ctrl(**bad)["u"]).all()
            assert "ENONFINITE" in ctrl.last_error
            # and the next evaluation is clean again (the cycle starts with a reset)
            again = ctrl(**{k: v[:, 1] for k, v in inputs.items()})
            assert np.array_equal(again["u"], got[1]["u"])
        finally:
            ctrl.close()


def test_closed_loop_through_the_fmus_equals_the_symbolic_controller(repaired, repaired_fmus):
    """The simulator with the five followers' FMUs as its controllers (FMPy's FMU2Slave,
    wired as test_sil wires the compiled C) reproduces the symbolic trajectory to test_sil's
    1e-9, and every right-hand side and saved u was evaluated by the FMU binaries."""
    from codegen.cosim import fmu_controllers
    from fodesign.simulation import Callables

    pkg, _ = repaired_fmus
    sym = fodesign.simulate(repaired, controller="symbolic", t_end=LOOP_T_END)
    fmus = fmu_controllers(repaired, [m.path for m in pkg.fmus])
    try:
        ctrls = Callables(fmus, name="fmu", proposed_law=True)
        run = fodesign.simulate(repaired, controller=ctrls, t_end=LOOP_T_END)
        # one FMU cycle per right-hand side (two per pece step) and per saved row's u
        evals = run.options.solver_stats.f_evals + len(run.t)
        assert [c.evaluations for c in fmus] == [evals] * repaired.n_followers
    finally:
        for c in fmus:
            c.close()
    assert sym.blowup is None and run.blowup is None
    assert run.options.controller == "fmu" and run.y.shape == sym.y.shape
    assert np.abs(run.y[-1] - run.y[0]).max() > 1.0  # the network moves: a real comparison
    scale = np.maximum(np.max(np.abs(sym.y), axis=0), 1.0)
    assert np.max(np.abs(run.y - sym.y) / scale) <= 1e-9
    assert np.max(np.abs(run.controls - sym.controls)) <= 1e-9 * max(
        1.0, np.abs(sym.controls).max()
    )


def test_fmu_controllers_refuse_fmus_of_other_followers(repaired, repaired_fmus, tmp_path):
    from codegen.cosim import FmuController, fmu_controllers

    pkg, _ = repaired_fmus
    paths = [m.path for m in pkg.fmus]
    with pytest.raises(ScenarioError) as err:
        fmu_controllers(repaired, paths[:-1])
    assert err.value.field == "fmu" and "expected 5 FMUs" in str(err.value)
    # F1 hears F3 and L6, F2 other agents: its FMU lacks F1's inputs
    with pytest.raises(ScenarioError) as err:
        FmuController(repaired, 0, paths[1])
    assert err.value.field == "fmu" and "obs_" in str(err.value)
    not_fmu = tmp_path / "x.fmu"
    not_fmu.write_bytes(b"not a zip")
    with pytest.raises(ScenarioError) as err:
        FmuController(repaired, 0, not_fmu)
    assert err.value.field == "fmu" and "expected an FMI 2.0 FMU" in str(err.value)
    with pytest.raises(ScenarioError) as err:
        FmuController(repaired, 0, tmp_path / "missing.fmu")
    assert err.value.field == "fmu" and "not a file" in str(err.value)
    # F1's FMU whose description carries another GUID: its binary refuses to instantiate
    other_guid = tmp_path / "F1.fmu"
    with zipfile.ZipFile(paths[0]) as src, zipfile.ZipFile(other_guid, "w") as dst:
        for item in src.infolist():
            blob = src.read(item)
            if item.filename == "modelDescription.xml":
                blob = blob.replace(pkg.fmus[0].guid.encode(), pkg.fmus[1].guid.encode())
            dst.writestr(item, blob)
    with pytest.raises(ScenarioError) as err:
        FmuController(repaired, 0, other_guid)
    assert err.value.field == "fmu" and "instantiates" in str(err.value)


def test_the_rates_are_read_only_locals_of_the_last_step(repaired, repaired_fmus, recording,
                                                        tmp_path):  # fmt: skip
    """``d_*`` locals: 0 before the first step, the law's rates of the step after it (the
    observer moves by about h^alpha/Gamma(alpha+1) times its rate), and not settable."""
    from math import gamma

    pkg, _ = repaired_fmus
    m, f = pkg.fmus[0], pkg.followers[0]
    md = read_model_description(str(m.path))
    locals_ = [v for v in md.modelVariables if v.causality == "local" and
               v.variability == "continuous"]  # fmt: skip
    n, r = repaired.n_state, repaired.fuzzy.n_rules
    assert [v.name for v in locals_[: n + 4]] == [f"d_obs[{k + 1}]" for k in range(n)] + \
        ["d_beta", "d_mu", "d_n_hat", "d_m_hat"]  # fmt: skip
    assert locals_[-1].name == f"d_xi_upper[{r},{n}]" and len(locals_) == n + 4 + 2 * r * n
    vr = [v.valueReference for v in locals_]
    fmu = Fmu(m, _unzip(m, tmp_path))
    try:
        fmu.start()
        assert fmu.slave.getReal(vr) == [0.0] * len(vr)
        inputs = _recorded_inputs(repaired, recording, f.index)
        obs0 = np.array(repaired.followers[f.index].observer_initial, dtype=float)
        out = fmu.step(inputs[0], pkg.dt_min)
        rates = np.array(fmu.slave.getReal(vr))
        alpha = float(repaired.followers[f.index].order)
        c_loc = pkg.dt_min**alpha / gamma(alpha + 1)  # the first step's exact weight
        assert np.allclose(out[n:], obs0 + c_loc * rates[:n], rtol=1e-12, atol=1e-14)
        assert np.any(rates != 0.0)
        with pytest.raises(FMICallException):
            fmu.slave.setReal(vr[:1], [1.0])
        assert "a calculated local" in fmu.log.messages[-1][2]
    finally:
        fmu.close()


# ----------------------------------------------------------------------------- CLI


def test_cli_writes_the_fmus_next_to_the_package(paper_fmus, paper):
    out, printed = paper_fmus
    for f in paper.followers:
        assert f"  {f.name}: {out / 'fmu' / f'{f.name}.fmu'}  FMI 2.0 Co-Simulation" in printed
    assert (out / "fod_paper_f1_step.c").is_file() and (out / "Makefile").is_file()


def _one_line_error(capsys, option: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"fodesign: error: {option}: expected"), err


def test_cli_fmu_with_a_file_as_output_dir_writes_nothing(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("x")
    assert cli_main(["codegen", "repaired", "--out", str(target), "--fmu"]) == 2
    _one_line_error(capsys, "--out")
    assert target.read_text() == "x" and sorted(os.listdir(tmp_path)) == ["file"]


def test_cli_fmu_without_a_compiler_names_fmu_and_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    out = tmp_path / "pkg"
    assert cli_main(["codegen", "repaired", "--out", str(out), "--fmu"]) == 2
    _one_line_error(capsys, "--fmu")
    assert sorted(os.listdir(tmp_path)) == []


def test_write_embedded_checks_fmu(repaired, tmp_path):
    with pytest.raises(ScenarioError) as err:
        write_embedded(repaired, tmp_path / "x", fmu="yes")
    assert err.value.field == "fmu"
    assert not (tmp_path / "x").exists()


def test_agent_names_that_collide_with_a_variable_are_refused(repaired):
    import dataclasses

    from codegen.fmu import fmu_variables

    nb = in_neighbors(repaired, 0)
    assert nb.leaders, "F1 hears a leader"
    leaders = list(repaired.leaders)
    old = leaders[nb.leaders[0]].name
    leaders[nb.leaders[0]] = dataclasses.replace(leaders[nb.leaders[0]], name="s")
    edges = tuple(("s" if a == old else a, "s" if b == old else b, w)
                  for a, b, w in repaired.edges)  # fmt: skip
    clash = dataclasses.replace(repaired, leaders=tuple(leaders), edges=edges)
    with pytest.raises(ScenarioError) as err:
        fmu_variables(clash, 0, dt_min=1e-3, horizon=1.0)
    assert err.value.field == "followers" and "s[1]" in str(err.value)
    ok = fmu_variables(repaired, 0, dt_min=1e-3, horizon=1.0)
    assert len(ok) == len({v.name for v in ok})


#: An FMI master in C for the memory checkers: the whole life cycle, a refused step, the FMU
#: state saved, serialised, restored into the instance, then reset (N_IN/N_OUT: -D).
MASTER_C = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

static int errors_logged = 0;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
  (void)env; (void)name; (void)category;
  if (status == fmi2Error) errors_logged += 1;
  fprintf(stderr, "%s\n", message);
}

static fmi2Real base[N_IN];

static int run(fmi2Component c, int from, int to, double h) { /* inputs: a function of step */
  fmi2ValueReference vin[N_IN];
  fmi2Real in[N_IN];
  size_t k;
  int step;
  for (k = 0; k < N_IN; ++k) vin[k] = (fmi2ValueReference)k;
  for (step = from; step < to; ++step) {
    for (k = 0; k < N_IN; ++k) in[k] = base[k] + 0.01 * sin(0.1 * step + (double)k);
    if (fmi2SetReal(c, vin, N_IN, in) || fmi2DoStep(c, step * h, h, fmi2True)) return 1;
  }
  return 0;
}

int main(int argc, char** argv) {
  fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
  fmi2ValueReference vin[N_IN], vout[N_OUT];
  fmi2Real out[N_OUT], again[N_OUT];
  fmi2FMUstate state = NULL, copy = NULL;
  fmi2Byte* bytes;
  size_t size, k;
  double h;
  fmi2Component c;
  if (argc < 3) return 9;
  h = atof(argv[2]);
  c = fmi2Instantiate("master", fmi2CoSimulation, argv[1], "", &cb, 0, 0);
  if (!c) return 10;
  for (k = 0; k < N_IN; ++k) vin[k] = (fmi2ValueReference)k;
  for (k = 0; k < N_OUT; ++k) vout[k] = (fmi2ValueReference)(N_IN + k);
  if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c) ||
      fmi2ExitInitializationMode(c) || fmi2GetReal(c, vin, N_IN, base)) return 11;
  if (run(c, 0, 200, h)) return 12;
  if (fmi2DoStep(c, 200 * h, 0.5 * h, fmi2True) != fmi2Error) return 13; /* refused */
  if (fmi2GetFMUstate(c, &state) || fmi2SerializedFMUstateSize(c, state, &size)) return 14;
  bytes = (fmi2Byte*)malloc(size);
  if (!bytes || fmi2SerializeFMUstate(c, state, bytes, size) ||
      fmi2DeSerializeFMUstate(c, bytes, size, &copy)) return 15;
  free(bytes);
  if (run(c, 200, 400, h) || fmi2GetReal(c, vout, N_OUT, out)) return 16;
  if (fmi2SetFMUstate(c, copy) || run(c, 200, 400, h) || fmi2GetReal(c, vout, N_OUT, again)) {
    return 17;
  }
  if (memcmp(out, again, sizeof(out)) != 0) return 18; /* the same run from the copy */
  for (k = 0; k < N_OUT; ++k) if (!isfinite(out[k])) return 19;
  if (fmi2FreeFMUstate(c, &state) || fmi2FreeFMUstate(c, &copy) || fmi2Reset(c)) return 20;
  if (fmi2Terminate(c)) return 21;
  fmi2FreeInstance(c);
  return errors_logged == 1 ? 0 : 22;
}
"""


@pytest.mark.parametrize("checker", ["valgrind", "sanitizers"])
def test_the_fmu_is_clean_under_memory_checkers(checker, repaired_fmus, tmp_path, c_compiler):
    from tests.codegen.support import sanitizers_work, which

    pkg, _ = repaired_fmus
    m = pkg.fmus[0]
    cc = "gcc" if which("gcc") else c_compiler[0]
    if checker == "valgrind" and which("valgrind") is None:
        pytest.skip("valgrind not installed")
    if checker == "sanitizers" and not sanitizers_work(cc):
        pytest.skip(f"{cc} cannot build AddressSanitizer/UBSan programs")
    d = _unzip(m, tmp_path)
    src = d / "sources"
    (tmp_path / "master.c").write_text(MASTER_C)
    md = read_model_description(str(d))
    files = [str(src / s) for s in md.buildConfigurations[0].sourceFileSets[0].sourceFiles]
    n_in, n_out = len(m.references("input")), len(m.references("output"))
    flags = ["-g", "-O1", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    if checker == "sanitizers":
        flags += ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    exe = tmp_path / "master"
    r = subprocess.run([cc, *flags, f"-DN_IN={n_in}", f"-DN_OUT={n_out}", f"-I{src}",
                        str(tmp_path / "master.c"), *files, "-o", str(exe), "-lm"],
                       capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 0 and r.stderr == "", r.stderr
    cmd = [str(exe), md.guid, repr(pkg.dt_min)]
    if checker == "valgrind":
        cmd = ["valgrind", "--error-exitcode=99", "--leak-check=full",
               "--errors-for-leak-kinds=all", "--track-origins=yes", *cmd]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True)
    assert run.returncode == 0, (run.returncode, run.stderr[-3000:])
    assert f"{pkg.followers[0].macro}_EDT" in run.stderr  # the refused step, logged
