"""The followers' FMUs as the simulator's controllers (software in the loop through FMI).

``fodesign.simulate`` integrates the observer and adaptive states (6), (15)-(17) with the plants
in one Caputo solve, so at every right-hand-side evaluation it needs a *stateless* evaluation
of the law: ``u`` (9) and the rates ``d_obs``, ``d_beta`` ... at the states it holds (the
interface of :func:`fodesign.symbolic.follower_controller`, as the compiled C controllers of
:mod:`codegen.compiled` give it). A follower's FMU (:mod:`codegen.fmu`) is stateful: its
``fmi2DoStep`` evaluates the law at its own states and then integrates them. This adapter gets
the stateless evaluation through the standard FMI 2.0 calls alone, per evaluation::

    fmi2Reset; fmi2SetupExperiment
    fmi2SetReal(parameters obs0 ... xi_upper0 := the simulator's controller states,
                inputs s, obs_<Fj>, <Lm> := the simulator's plant, neighbours and leaders)
    fmi2EnterInitializationMode; fmi2ExitInitializationMode
    fmi2DoStep(0, DT_MIN)         # the law at exactly those states, then one step
    fmi2GetReal(u[k], d_obs[k], d_beta, ..., d_xi_upper[r,k])

``u`` is the output of the step (control (9) at its start) and the ``d_*`` locals are the
rates that step integrated (f_k, D^alpha of the states at its start); the step's own update of
the states is dropped (the next evaluation resets), so the FMU's bounded-memory integrator does
not enter the trajectory: the simulator integrates the states exactly as for the compiled C
path, and every number of ``u`` and of the rates comes out of the FMU binary, loaded with
FMPy's :class:`fmpy.fmi2.FMU2Slave`. The law's clock input ``t`` is not passed (the FMU's
controller clock restarts at 0 on every reset; the paper's law does not read ``t``).

Use::

    from codegen.cosim import fmu_controllers
    paths = [Path("out/fmu") / f"{f.name}.fmu" for f in sc.followers]  # follower order
    ctrls = Callables(fmu_controllers(sc, paths), name="fmu", proposed_law=True)
    traj = fodesign.simulate(sc, controller=ctrls)

FMPy is needed here only (``pip install fmpy``); it is imported when an adapter is built.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import tempfile
import weakref
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from codegen.compiled import flat_slices, pack_named
from codegen.fmu import fmu_variables
from fodesign.errors import ScenarioError
from fodesign.scenario.model import Scenario
from fodesign.symbolic import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS
from fodesign.symbolic.controller import in_neighbors

__all__ = ["FmuController", "fmu_controllers"]

#: Where each FMU variable (by its ``member`` in :func:`codegen.fmu.fmu_variables`) comes from
#: in the controller's named inputs (parameters and inputs) or goes to in its named outputs.
_FROM_INPUT = {"params.obs": "obs", "params.beta": "beta", "params.mu": "mu",
               "params.n_hat": "n_hat", "params.m_hat": "m_hat",
               "params.xi_lower": "xi_lower", "params.xi_upper": "xi_upper", "in.s": "s",
               "in.obs_neighbors": "obs_neighbors", "in.leaders": "leaders"}  # fmt: skip


def _fmpy():
    try:
        import fmpy
        from fmpy import fmi2
        from fmpy.fmi1 import FMICallException
        from fmpy.logging import addLoggerProxy
    except ImportError as exc:
        raise ScenarioError("fmu", f"expected FMPy to load the FMUs (pip install fmpy), got "
                                   f"{exc}") from None  # fmt: skip
    return fmpy, fmi2, FMICallException, addLoggerProxy


def _release(slave, directory: str) -> None:
    try:
        slave.terminate()
    finally:
        slave.freeInstance()  # and unloads the library
        shutil.rmtree(directory, ignore_errors=True)


class FmuController:
    """Follower ``i``'s FMU as a stateless controller of :func:`fodesign.simulate`.

    Called like :func:`fodesign.symbolic.follower_controller` (named inputs, a dict of named
    outputs) and with the flat protocol of :mod:`fodesign.simulation.flat` (``input_slices``,
    ``output_slices``, ``n_in_total``, ``n_out_total``, ``call_into``); each evaluation is one
    reset-initialise-step cycle of the FMU (module docstring). A step the FMU refuses (e.g.
    non-finite inputs, or the law turning non-finite) gives NaN outputs, which the simulator
    records as a blow-up, and its logged message in :attr:`last_error`.

    Parameters
    ----------
    scenario : Scenario
        The scenario the FMU was generated from. Its variables are checked against follower
        ``i``'s by name; the gains are compiled into the FMU, so an FMU of another scenario
        with the same agents and other numbers is not detected.
    i : int
        Follower index (0-based).
    path : path
        The follower's ``.fmu`` (``fodesign codegen SCENARIO --out DIR --fmu``:
        ``DIR/fmu/<follower>.fmu``).

    Raises
    ------
    fodesign.errors.ScenarioError
        Field ``fmu``: FMPy is missing, the file is not an FMI 2.0 Co-Simulation FMU, or its
        variables are not those of follower ``i`` of ``scenario``.

    Attributes
    ----------
    evaluations : int
        Reset-initialise-step cycles run (one per evaluation, refused ones included).
    """

    def __init__(self, scenario: Scenario, i: int, path: str | os.PathLike) -> None:
        fmpy, fmi2, self._call_error, add_proxy = _fmpy()
        fol = scenario.followers[i]
        self.path, self.follower = Path(path), fol.name
        if not self.path.is_file():
            raise ScenarioError("fmu", f"expected the FMU file of {fol.name}, got "
                                       f"{str(self.path)!r} (not a file)")  # fmt: skip
        tmp = tempfile.mkdtemp(prefix=f"fodesign-fmu-{i}-")
        try:
            md = self._read(fmpy, tmp)
            self._check(md, scenario, i)
            slave = fmi2.FMU2Slave(guid=md.guid, unzipDirectory=tmp,
                                   modelIdentifier=md.coSimulation.modelIdentifier,
                                   instanceName=f"fodesign-{fol.name}")  # fmt: skip
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        self.last_error: str | None = None

        def log(env, name, status, category, message):  # errors only (logging is off)
            self.last_error = message.decode(errors="replace")

        cb = fmi2.fmi2CallbackFunctions()
        self._logger = fmi2.fmi2CallbackLoggerTYPE(log)  # kept alive with the callbacks
        cb.logger = self._logger
        cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmpy.free)
        add_proxy(ctypes.byref(cb))
        self._callbacks = cb
        try:
            slave.instantiate(callbacks=cb)
        except Exception as exc:  # NULL instance: e.g. the GUID does not match the binary
            slave.freeLibrary()
            shutil.rmtree(tmp, ignore_errors=True)
            raise ScenarioError("fmu", f"expected an FMU that instantiates, got "
                                       f"{str(self.path)!r} ({exc})") from None  # fmt: skip
        self._slave = slave
        self._finalizer = weakref.finalize(self, _release, slave, tmp)
        self.dt = float(slave.getReal([self._vr_dt_min])[0])
        self.evaluations = 0

    def _read(self, fmpy, tmp: str):
        try:
            fmpy.extract(str(self.path), unzipdir=tmp)
            md = fmpy.read_model_description(tmp)
        except Exception as exc:  # a zip or XML error: not an FMU
            raise ScenarioError("fmu", f"expected an FMI 2.0 FMU for {self.follower}, got "
                                       f"{str(self.path)!r} ({exc})") from None  # fmt: skip
        if md.fmiVersion != "2.0" or md.coSimulation is None:
            raise ScenarioError("fmu", f"expected an FMI 2.0 Co-Simulation FMU for "
                                       f"{self.follower}, got FMI {md.fmiVersion} without it "
                                       f"in {str(self.path)!r}")  # fmt: skip
        return md

    def _check(self, md, scenario: Scenario, i: int) -> None:
        """Map the FMU's value references onto the named inputs and outputs, by name."""
        n, r = scenario.n_state, scenario.fuzzy.n_rules
        nb = in_neighbors(scenario, i)
        nx = n + 4 + 2 * r * n
        in_sizes = [n, n, 1, 1, 1, 1, r * n, r * n, n * len(nb.followers), n * len(nb.leaders), 1]
        out_sizes = [n, n, 1, 1, 1, 1, r * n, r * n]
        self.input_names, self.output_names = tuple(CONTROLLER_INPUTS), tuple(CONTROLLER_OUTPUTS)
        self.input_slices = flat_slices(self.input_names, in_sizes)
        self.output_slices = flat_slices(self.output_names, out_sizes)
        self.n_in_total, self.n_out_total = sum(in_sizes), sum(out_sizes)

        want = fmu_variables(scenario, i, dt_min=1.0, horizon=2.0)  # names and members only
        got = {v.name: (v.causality, v.valueReference) for v in md.modelVariables}
        missing = [v.name for v in want if got.get(v.name, (None,))[0] != v.causality]
        if missing:
            raise ScenarioError("fmu", (
                f"expected the FMU of follower {self.follower} of scenario {scenario.name!r} "
                f"(fodesign codegen --fmu), got {str(self.path)!r} without "
                f"{', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}"))  # fmt: skip
        set_vr, set_from, get_vr, get_to = [], [], [], []
        for v in want:
            vr = got[v.name][1]
            if v.member in _FROM_INPUT:
                set_vr.append(vr)
                set_from.append(self.input_slices[_FROM_INPUT[v.member]].start + v.element)
            elif v.member == "out.u":
                get_vr.append(vr)
                get_to.append(self.output_slices["u"].start + v.element)
            elif v.member == "rates":  # the law's outputs after u, in order
                get_vr.append(vr)
                get_to.append(n + v.element)
            elif v.name == "DT_MIN":
                self._vr_dt_min = vr
        assert len(set_from) == self.n_in_total - 1 and len(get_to) == self.n_out_total == n + nx
        # prebuilt arrays for FMPy's checked fmi2SetReal/fmi2GetReal (fmi2ValueReference is
        # unsigned int): no list conversion per evaluation
        self._set_vr = (ctypes.c_uint * len(set_vr))(*set_vr)
        self._get_vr = (ctypes.c_uint * len(get_vr))(*get_vr)
        self._set_from = np.asarray(set_from, dtype=np.intp)
        self._get_to = np.asarray(get_to, dtype=np.intp)
        self._set_buf = np.zeros(len(set_vr))
        self._get_buf = np.zeros(len(get_vr))
        dbl = ctypes.POINTER(ctypes.c_double)
        self._set_ptr = self._set_buf.ctypes.data_as(dbl)
        self._get_ptr = self._get_buf.ctypes.data_as(dbl)

    # ------------------------------------------------------------------ calls
    def call_into(self, inputs: np.ndarray, outputs: np.ndarray) -> None:
        """Flat path: ``inputs`` (``n_in_total``, :attr:`input_slices`) -> ``outputs``
        (``n_out_total``, :attr:`output_slices`), through one FMU cycle."""
        s = self._slave
        c = s.component
        inputs.take(self._set_from, out=self._set_buf)
        s.fmi2Reset(c)
        s.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)
        s.fmi2SetReal(c, self._set_vr, len(self._set_buf), self._set_ptr)
        s.fmi2EnterInitializationMode(c)
        try:
            s.fmi2ExitInitializationMode(c)  # refuses non-finite controller states
            s.fmi2DoStep(c, 0.0, self.dt, 1)
        except self._call_error:
            outputs[:] = np.nan
            return
        finally:
            self.evaluations += 1
        s.fmi2GetReal(c, self._get_vr, len(self._get_buf), self._get_ptr)
        outputs[self._get_to] = self._get_buf

    def __call__(self, **named) -> dict[str, np.ndarray]:
        """Evaluate with the named inputs of ``follower_controller`` (missing ones are 0)."""
        flat = pack_named(self.input_slices, self.n_in_total, named, "inputs")
        out = np.empty(self.n_out_total)
        self.call_into(flat, out)
        return {name: out[sl].copy() for name, sl in self.output_slices.items()}

    def close(self) -> None:
        """Free the FMU instance, unload its library and remove the unzipped copy."""
        self._finalizer()

    def __repr__(self) -> str:
        return f"FmuController({self.follower!r}, path={str(self.path)!r})"


def fmu_controllers(scenario: Scenario, paths: Sequence[str | os.PathLike]) -> list[FmuController]:
    """One :class:`FmuController` per follower, from their FMUs in follower order.

    Parameters
    ----------
    scenario : Scenario
    paths : sequence of path
        ``Q`` FMU files, follower ``i``'s at position ``i`` (``DIR/fmu/<follower>.fmu``).

    Raises
    ------
    fodesign.errors.ScenarioError
        Field ``fmu``: not one path per follower, or an FMU that does not fit its follower.
    """
    paths = list(paths)
    if len(paths) != scenario.n_followers:
        raise ScenarioError("fmu", f"expected {scenario.n_followers} FMUs (one per follower), "
                                   f"got {len(paths)}")  # fmt: skip
    made: list[FmuController] = []
    try:
        for i, p in enumerate(paths):
            made.append(FmuController(scenario, i, p))
    except BaseException:
        for m in made:
            m.close()
        raise
    return made
