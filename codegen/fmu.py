"""The embedded controllers as FMI 2.0 Co-Simulation FMUs (``fodesign codegen --fmu``).

One FMU per follower, ``DIR/fmu/<follower>.fmu``: a zip holding ``modelDescription.xml``,
``sources/`` (the package's own ``P law.c/.h``, ``P sizes.h`` and ``P step.c/.h``, byte for
byte, plus the FMI wrapper ``P fmu.c`` rendered from ``codegen/templates/fmu.c.in`` and the
FMI 2.0 headers) and ``binaries/<platform>/<id>.so`` compiled from those sources with the
strict flags of :mod:`fodesign.compiler`. The law is not written twice: ``fmi2DoStep`` calls
``P step`` of the embedded package (observer (6)-(7), control (9), adaptive laws (15)-(17) and
the bounded-memory Caputo integrator of :mod:`codegen.soe`).

Variables (``variableNamingConvention="structured"``, components counted from 1):

- inputs: the step's inputs ``P inputs`` -- own plant state ``s[k]``, the in-neighbours'
  observers ``obs_<Fj>[k]``, the leaders' states ``<Lm>[k]``; start values: the scenario's
  initial states;
- outputs: ``u[k]``, control (9) computed at the step's start ``t_k`` from the inputs set
  then (apply it over ``[t_k, t_k + h)``: step the controller before the plant), and
  ``obs_<Fi>[k]``, the observer at the step's end, for the out-neighbours (the name their
  inputs carry). Neither depends directly on the inputs after the step (no feedthrough);
- parameters (fixed): the initial controller states ``P params`` -- ``obs0[k]``, ``beta0``,
  ``mu0``, ``n_hat0``, ``m_hat0``, ``xi_lower0[r,k]``, ``xi_upper0[r,k]`` -- with the
  scenario's values as start values;
- constants ``DT_MIN`` and ``HORIZON`` of the memory kernel; ``DefaultExperiment/stepSize``
  is ``DT_MIN``;
- calculated locals (readable, not ports): the rates the last step integrated, ``d_obs[k]``,
  ``d_beta``, ``d_mu``, ``d_n_hat``, ``d_m_hat``, ``d_xi_lower[r,k]``, ``d_xi_upper[r,k]`` --
  D^alpha of the controller states (6), (15)-(17) at the step's start, the law's outputs next
  to ``u`` (0 before the first step). With the parameters they make the FMU evaluate the law
  at states a master sets (:mod:`codegen.cosim`).

A step below ``DT_MIN`` (or any status other than OK) makes ``fmi2DoStep`` return
``fmi2Error``, logs the status's name (category ``logStatusError``) and leaves the state
unchanged.

``canGetAndSetFMUstate`` and ``canSerializeFMUstate`` are declared: the state is plain data
(the controller's context and every variable's value). The controller's clock starts at 0 at
the experiment's start time; ``fmi2DoStep`` refuses a communication point other than the FMU's
own time (the controller has memory: a master rolls back with ``fmi2SetFMUstate``).

The FMI 2.0 headers in ``codegen/templates/fmi2/`` are the Modelica Association's files
(2-clause BSD licence, in their comments) exactly as FMPy ships them in its package data
(``fmpy/c-code``); a test checks they are byte-identical to the installed FMPy's copy.
"""

from __future__ import annotations

import hashlib
import io
import os
import re
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

from codegen.c_source import c_double as _num
from codegen.c_source import template as _template
from codegen.c_source import version_stamp as _common
from fodesign.atomic import write_bytes, write_text
from fodesign.compiler import CompilerNotFoundError, compile_library, find_compiler
from fodesign.errors import ScenarioError
from fodesign.scenario.model import Scenario
from fodesign.symbolic.controller import in_neighbors

if TYPE_CHECKING:  # embedded calls this module; the type is for readers only
    from codegen.embedded import EmbeddedFollower

#: The FMI 2.0 headers shipped in ``codegen/templates/fmi2/`` (copied from FMPy, unchanged).
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: ``binaries/<platform>`` and the library suffix of FMI 2.0 on the platforms it names.
PLATFORMS = {"linux": ("linux64", ".so"), "darwin": ("darwin64", ".dylib")}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: Fixed timestamp of the zip entries (the same sources give the same FMU bytes).
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class FmuVariable:
    """One ScalarVariable of a follower's FMU (``value_reference`` = index - 1)."""

    name: str
    value_reference: int
    causality: str  # input | output | parameter | local
    variability: str  # continuous | fixed | constant
    initial: str | None  # None: the default of the causality/variability pair
    start: float | None
    member: str  # C member designator in ``P fmu_data`` (``in.s``, ``params.beta`` ...)
    element: int  # index in that member (0 for a scalar)
    description: str


@dataclass(frozen=True)
class FollowerFmu:
    """What :func:`write_fmus` wrote for one follower."""

    follower: str
    model_identifier: str
    guid: str
    path: Path
    variables: tuple[FmuVariable, ...]

    def references(self, causality: str) -> list[int]:
        """Value references of the variables of ``causality``, in order."""
        return [v.value_reference for v in self.variables if v.causality == causality]


def fmu_platform() -> tuple[str, str]:
    """``(binaries folder, library suffix)`` of this machine, e.g. ``("linux64", ".so")``.

    Raises
    ------
    fodesign.errors.ScenarioError
        Field ``fmu``: a platform FMI 2.0 has no 64-bit binary folder for here.
    """
    key = "darwin" if sys.platform == "darwin" else "linux" if sys.platform.startswith(
        "linux") else sys.platform  # fmt: skip
    if key not in PLATFORMS or sys.maxsize <= 2**32:
        raise ScenarioError("fmu", f"expected 64-bit Linux or macOS to compile the FMU "
                                   f"binaries, got {sys.platform!r}")  # fmt: skip
    return PLATFORMS[key]


def fmu_compiler(cc: str | None = None) -> list[str]:
    """The C compiler the FMUs are built with, checked before anything is generated.

    Raises
    ------
    fodesign.errors.ScenarioError
        Field ``fmu``: no C compiler (``$CC`` or ``cc`` on ``PATH``) or an unsupported platform.
    """
    fmu_platform()
    try:
        return find_compiler(cc)
    except CompilerNotFoundError as exc:
        spec = cc if cc is not None else os.environ.get("CC") or "cc"
        raise ScenarioError("fmu", f"expected a C compiler to build the FMUs ($CC or cc on "
                                   f"PATH), got {spec!r} ({exc})") from None  # fmt: skip


def _agent(name: str) -> str:
    """A structured-name identifier for an agent's name (quoted if it is not one)."""
    if _IDENT.match(name):
        return name
    return "'" + name.replace("\\", "\\\\").replace("'", "\\'") + "'"


def fmu_variables(
    scenario: Scenario, i: int, *, dt_min: float, horizon: float
) -> tuple[FmuVariable, ...]:
    """The ScalarVariables of follower ``i``'s FMU, in value-reference order.

    Parameters
    ----------
    scenario : Scenario
    i : int
        Follower index.
    dt_min, horizon : float
        The memory kernel's ``DT_MIN`` and ``HORIZON`` (the values of the two constants).

    Raises
    ------
    fodesign.errors.ScenarioError
        Field ``followers`` when two agents' names give the same variable name.
    """
    sc = scenario
    fol = sc.followers[i]
    nb = in_neighbors(sc, i)
    n, r = sc.n_state, sc.fuzzy.n_rules
    rows: list[tuple] = []

    def add(name, causality, variability, initial, start, member, element, description):
        rows.append((name, causality, variability, initial, start, member, element,
                     description))  # fmt: skip

    for k in range(n):
        add(f"s[{k + 1}]", "input", "continuous", None, fol.initial[k], "in.s", k,
            f"own plant state s_{fol.name}, component {k + 1}")  # fmt: skip
    for m, j in enumerate(nb.followers):
        other = sc.followers[j]
        for k in range(n):
            add(f"obs_{_agent(other.name)}[{k + 1}]", "input", "continuous", None,
                other.observer_initial[k], "in.obs_neighbors", m * n + k,
                f"observer Upsilon_{other.name} (6) of in-neighbour {other.name}, "
                f"component {k + 1}")  # fmt: skip
    for m, kk in enumerate(nb.leaders):
        ld = sc.leaders[kk]
        for k in range(n):
            add(f"{_agent(ld.name)}[{k + 1}]", "input", "continuous", None, ld.initial[k],
                "in.leaders", m * n + k,
                f"state of leader {ld.name}, component {k + 1}")  # fmt: skip
    for k in range(n):
        add(f"u[{k + 1}]", "output", "continuous", "calculated", None, "out.u", k,
            f"control u_{fol.name} (9) at the step's start, from the inputs set then (apply "
            f"over the step), component {k + 1}")  # fmt: skip
    for k in range(n):
        add(f"obs_{_agent(fol.name)}[{k + 1}]", "output", "continuous", "calculated", None,
            "out.obs", k, f"observer Upsilon_{fol.name} (6) at the step's end (to the "
            f"out-neighbours), component {k + 1}")  # fmt: skip

    from fodesign.symbolic.assembly import initial_adaptive

    row = initial_adaptive(sc)[i]  # beta, mu, n_hat, m_hat, xi_lower, xi_upper
    for k in range(n):
        add(f"obs0[{k + 1}]", "parameter", "fixed", "exact", fol.observer_initial[k],
            "params.obs", k,
            f"initial observer Upsilon_{fol.name}(0), component {k + 1}")  # fmt: skip
    gains = (("beta0", "beta (15)"), ("mu0", "mu (15)"), ("n_hat0", "N hat (15)"),
             ("m_hat0", "M hat (15)"))  # fmt: skip
    for m, (name, what) in enumerate(gains):
        add(name, "parameter", "fixed", "exact", row[m], f"params.{name[:-1]}", 0,
            f"initial adaptive gain {what}")  # fmt: skip
    rn = r * n
    for off, side in ((4, "lower"), (4 + rn, "upper")):
        for q in range(r):
            for k in range(n):
                add(f"xi_{side}0[{q + 1},{k + 1}]", "parameter", "fixed", "exact",
                    row[off + q * n + k], f"params.xi_{side}", q * n + k,
                    f"initial fuzzy weight Xi_{side} (16)-(17), rule {q + 1}, component "
                    f"{k + 1}")  # fmt: skip
    add("DT_MIN", "local", "constant", "exact", dt_min, "constants", 0,
        "smallest step [s] for which the memory kernel's error bound holds")  # fmt: skip
    add("HORIZON", "local", "constant", "exact", horizon, "constants", 1,
        "time [s] up to which the memory kernel's error bound holds")  # fmt: skip
    # the rates the last step integrated, f_k = D^alpha x at t_k (the law's outputs next to u):
    # read with u they give a master the law's full evaluation at the states it set
    rates = [("d_obs", n, f"observer Upsilon_{fol.name} (6)")]
    rates += [(f"d_{g}", 1, f"adaptive gain {what}") for g, what in
              (("beta", "beta (15)"), ("mu", "mu (15)"), ("n_hat", "N hat (15)"),
               ("m_hat", "M hat (15)"))]  # fmt: skip
    rates += [(f"d_xi_{side}", rn, f"fuzzy weight Xi_{side} ({eq})")
              for side, eq in (("lower", "16"), ("upper", "17"))]  # fmt: skip
    off = 0
    for name, size, what in rates:
        for e in range(size):
            if size == 1:
                label, comp = name, ""
            elif size == n:
                label, comp = f"{name}[{e + 1}]", f", component {e + 1}"
            else:  # (rules x n), row-major
                label = f"{name}[{e // n + 1},{e % n + 1}]"
                comp = f", rule {e // n + 1}, component {e % n + 1}"
            add(label, "local", "continuous", "calculated", None, "rates", off + e,
                f"D^alpha of the {what}{comp} at the last step's start t_k, from the inputs "
                f"set then (the rate that step integrated; 0 before the first step)")  # fmt: skip
        off += size
    names = [row[0] for row in rows]
    if len(set(names)) != len(names):  # e.g. a leader called "u" or "s"
        dup = sorted({x for x in names if names.count(x) > 1})
        raise ScenarioError("followers", f"expected agent names that give distinct FMU "
                            f"variable names, got {', '.join(dup)} twice for "
                            f"{fol.name}")  # fmt: skip
    return tuple(
        FmuVariable(name=nm, value_reference=vr, causality=c, variability=v, initial=ini,
                    start=None if s is None else float(s), member=mem, element=el,
                    description=d)
        for vr, (nm, c, v, ini, s, mem, el, d) in enumerate(rows)
    )  # fmt: skip


def _var_table(variables, prefix: str, macro: str) -> str:
    kinds = {"input": "INPUT", "output": "OUTPUT", "parameter": "PARAMETER", "local": "LOCAL"}
    lines = []
    for v in variables:
        start = _num(v.start) if v.causality == "input" else "0.0"
        kind = "CONSTANT" if v.variability == "constant" else kinds[v.causality]
        lines.append(
            f"  {{{macro}_{kind}, offsetof({prefix}fmu_data, {v.member}) + "
            f"{v.element} * sizeof(double), {start}}}, /* {v.value_reference}: {v.name} */"
        )
    return "\n".join(lines)


def model_description(scenario: Scenario, f: EmbeddedFollower, variables, *, model_id: str,
                      guid: str, sources: list[str], dt: float, horizon: float,
                      tol: float) -> str:  # fmt: skip
    """Text of ``modelDescription.xml`` (FMI 2.0, Co-Simulation)."""
    common = _common()
    q = quoteattr
    desc = (
        f"fodesign embedded controller of follower {f.name} (scenario {scenario.name}): "
        f"observer (6)-(7), control (9), adaptive laws (15)-(17), Caputo order "
        f"{f.kernel.alpha:g} with a {f.kernel.n_modes}-mode memory kernel of relative error "
        f"<= {tol:g} for DT_MIN = {dt:g} s <= t <= HORIZON = {horizon:g} s; steps below DT_MIN "
        f"are refused"
    )
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={q(model_id)} guid={q(guid)}',
        f"  description={q(desc)}",
        f"  generationTool={q('fodesign ' + common['fodesign_version'])}",
        '  variableNamingConvention="structured" numberOfEventIndicators="0">',
        f'  <CoSimulation modelIdentifier={q(model_id)} needsExecutionTool="false"',
        '    canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"',
        '    maxOutputDerivativeOrder="0" canRunAsynchronuously="false"',
        '    canBeInstantiatedOnlyOncePerProcess="false"',
        '    canNotUseMemoryManagementFunctions="false"',
        '    canGetAndSetFMUstate="true" canSerializeFMUstate="true"',
        '    providesDirectionalDerivative="false">',
        "    <SourceFiles>",
        *(f"      <File name={q(s)}/>" for s in sources),
        "    </SourceFiles>",
        "  </CoSimulation>",
        "  <LogCategories>",
        '    <Category name="logStatusError" description="a call returned fmi2Error (always '
        'logged)"/>',
        "  </LogCategories>",
        f'  <DefaultExperiment startTime="0.0" stepSize={q(_num(dt))}/>',
        "  <ModelVariables>",
    ]
    for v in variables:
        attrs = (f"name={q(v.name)} valueReference=\"{v.value_reference}\" "
                 f"description={q(v.description)} causality=\"{v.causality}\" "
                 f"variability=\"{v.variability}\"")  # fmt: skip
        if v.initial is not None and v.causality != "input":
            attrs += f' initial="{v.initial}"'
        real = "<Real/>" if v.start is None else f"<Real start={q(_num(v.start))}/>"
        out.append(f"    <!-- index {v.value_reference + 1} -->")
        out.append(f"    <ScalarVariable {attrs}>{real}</ScalarVariable>")
    out.append("  </ModelVariables>")
    index = {v.name: v.value_reference + 1 for v in variables}
    outputs = [v for v in variables if v.causality == "output"]
    out += ["  <ModelStructure>", "    <Outputs>"]
    # after a step the outputs depend on the inputs of that step, not on the current ones
    out += [f'      <Unknown index="{index[v.name]}" dependencies=""/>' for v in outputs]
    out += ["    </Outputs>", "    <InitialUnknowns>"]
    for v in outputs:  # before the first step: u = 0, obs = obs0
        dep = str(index[f"obs0[{v.element + 1}]"]) if v.member == "out.obs" else ""
        out.append(f'      <Unknown index="{index[v.name]}" dependencies="{dep}"/>')
    out += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(out)


def _fmi_header(name: str) -> bytes:
    return resources.files("codegen").joinpath("templates", "fmi2", name).read_bytes()


def _zip(root: Path) -> bytes:
    """The folder ``root`` as a zip (sorted entries, fixed timestamps)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(root.rglob("*")):
            if p.is_dir():
                continue
            info = zipfile.ZipInfo(p.relative_to(root).as_posix(), date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if os.access(p, os.X_OK) else 0o644) << 16
            zf.writestr(info, p.read_bytes())
    return buf.getvalue()


def write_fmus(
    scenario: Scenario,
    stage: str | os.PathLike,
    followers,
    *,
    dt: float,
    horizon: float,
    tol: float,
    cc: str | None = None,
) -> tuple[FollowerFmu, ...]:
    """Write ``stage/fmu/<follower>.fmu`` for every follower of an embedded package in ``stage``.

    ``stage`` holds the package's step layer and law sources (:func:`codegen.write_embedded`
    calls this inside its staging directory); each FMU is assembled and compiled in a
    temporary directory and only the zip is written into ``stage/fmu``.

    Parameters
    ----------
    scenario : Scenario
    stage : path
        The embedded package's (staging) directory.
    followers : sequence of EmbeddedFollower
    dt, horizon, tol : float
        The package's ``DT_MIN``, ``HORIZON`` and kernel tolerance (stated in the FMU).
    cc : str, optional
        C compiler command (:func:`fodesign.compiler.find_compiler`).

    Returns
    -------
    tuple of FollowerFmu
    """
    stage = Path(stage)
    plat, suffix = fmu_platform()
    common = dict(_common(), scenario=scenario.name)
    written = []
    for f in followers:
        p = f.prefix
        model_id = p.rstrip("_")
        variables = fmu_variables(scenario, f.index, dt_min=dt, horizon=horizon)
        own = [f"{p}law.c", f"{p}law.h", f"{p}sizes.h", f"{p}step.c", f"{p}step.h"]
        sources = [f"{p}law.c", f"{p}step.c", f"{p}fmu.c"]
        texts = {name: (stage / name).read_bytes() for name in own}
        table = _var_table(variables, p, f.macro)
        digest = hashlib.sha256()
        for blob in (*texts.values(), table.encode(), _template("fmu.c.in").template.encode(),
                     model_description(scenario, f, variables, model_id=model_id, guid="",
                                       sources=sources, dt=dt, horizon=horizon,
                                       tol=tol).encode()):  # fmt: skip
            digest.update(hashlib.sha256(blob).digest())
        guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "fodesign:" + digest.hexdigest())) + "}"
        wrapper = _template("fmu.c.in").substitute(
            common, prefix=p, MACRO=f.macro, model_id=model_id, follower=f.name, guid=guid,
            n_vars=len(variables), var_table=table,
        )  # fmt: skip
        with tempfile.TemporaryDirectory(prefix=f".{model_id}-fmu.") as tmp:
            root = Path(tmp) / "fmu"
            src = root / "sources"
            for name, blob in texts.items():
                write_bytes(src / name, blob)
            for name in FMI_HEADERS:
                write_bytes(src / name, _fmi_header(name))
            write_text(src / f"{p}fmu.c", wrapper)
            compile_library([src / s for s in sources],
                            root / "binaries" / plat / f"{model_id}{suffix}", cc=cc,
                            include_dirs=[src])  # fmt: skip
            write_text(root / "modelDescription.xml", model_description(
                scenario, f, variables, model_id=model_id, guid=guid, sources=sources, dt=dt,
                horizon=horizon, tol=tol))  # fmt: skip
            path = write_bytes(stage / "fmu" / f"{f.name}.fmu", _zip(root))
        written.append(FollowerFmu(follower=f.name, model_identifier=model_id, guid=guid,
                                   path=path, variables=variables))  # fmt: skip
    return tuple(written)
