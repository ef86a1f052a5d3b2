"""C sources of each follower's controller (observer (6)-(7), control (9), laws (15)-(17)).

:func:`generate_controller` asks CasADi's ``CodeGenerator`` for the C code of
:func:`fodesign.symbolic.follower_controller` and writes, for follower ``i`` with prefix
``P = symbol_prefix(scenario, i)`` (e.g. ``fod_paper_f1_``)::

    P law.c / P law.h   CasADi's source and header: entry point ``P law`` and its
                        ``P law_work``, ``P law_n_in``, ... ; internal helpers ``P cg_*``
    P sizes.h           the sizes as macros: ``FOD_PAPER_F1_N_STATE``, ``..._N_RULES``,
                        ``..._N_NEIGHBORS``, ``..._N_LEADERS``, ``..._SZ_IN_<NAME>``, ...
    manifest.json       scenario name and hash, hash of the Function's serialization and of
                        every file, versions of casadi and fodesign, the sizes

Every external symbol starts with ``P``. Sources are regenerated only when the manifest no
longer matches (the Function's serialization, the generator or casadi changed, or a file was
edited). The Function is rebuilt (a few ms) to compute its hash; everything after that is cached.

**Cache directory.** Sources and compiled libraries live in ``$FODESIGN_CACHE_DIR`` if set, else
in the platform's user cache directory (``platformdirs.user_cache_dir("fodesign")``, e.g.
``~/.cache/fodesign`` on Linux), under ``codegen/``. A cache directory that cannot be created or
written is reported as :class:`fodesign.errors.OutputPathError` naming ``FODESIGN_CACHE_DIR``
(exit 2 on the command line). Entries are written into a temporary sibling and moved into
place, so an interrupted generation leaves no partial entry.

The generated code is the Function's own instruction list (common subexpressions merged with
CasADi's ``cse``; outputs made dense), so it evaluates the same operations in the same order:
the C results equal CasADi's to rounding (in practice bit for bit, see tests/codegen).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from fodesign.atomic import staged_directory, write_json
from fodesign.compiler import (  # noqa: F401  (public here)
    CACHE_ENV,
    cache_root,
    silence_unused_parameters,
    writable_cache,
)
from fodesign.errors import ScenarioError
from fodesign.scenario.model import Scenario
from fodesign.symbolic import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS, follower_controller
from fodesign.symbolic.controller import in_neighbors
from fodesign.versions import package_versions

#: Bump when the emitted text changes for the same Function (invalidates every cache entry).
GENERATOR_VERSION = 1
#: CasADi CodeGenerator options (``prefix`` is added per follower).
CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double", "casadi_int": "long long"}

_SANITIZE = re.compile(r"[^0-9a-z]+")


def _index(scenario: Scenario, i: object, kind: str = "follower") -> int:
    count = scenario.n_followers
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < count:
        raise ValueError(f"{kind} index: expected an integer in [0, {count}), got {i!r}")
    return int(i)


def _ident(text: str) -> str:
    out = _SANITIZE.sub("_", text.lower()).strip("_")
    return out or "x"


def symbol_prefix(scenario: Scenario, i: int) -> str:
    """C symbol prefix of follower ``i``: ``fod_<scenario>_<follower>_`` in lower case.

    Characters other than ``[0-9a-z]`` become ``_`` (so ``"a-b"`` and ``"a_b"`` collide; the
    loader's names are identifiers already).
    """
    i = _index(scenario, i, "follower")
    return f"fod_{_ident(scenario.name)}_{_ident(scenario.followers[i].name)}_"


@dataclass(frozen=True)
class ControllerSizes:
    """Sizes of one follower's controller Function (all inputs and outputs dense columns)."""

    n_state: int
    n_rules: int
    n_neighbors: int
    n_leaders: int
    input_sizes: tuple[int, ...]
    output_sizes: tuple[int, ...]
    sz_arg: int
    sz_res: int
    sz_iw: int
    sz_w: int

    @property
    def n_ctrl_state(self) -> int:
        """Observer and adaptive states, ``n + 4 + 2 r n`` (``d_obs`` .. ``d_xi_upper``)."""
        return sum(self.output_sizes[1:])

    @property
    def n_in_total(self) -> int:
        return sum(self.input_sizes)

    @property
    def n_out_total(self) -> int:
        return sum(self.output_sizes)

    def as_dict(self) -> dict:
        return {
            "n_state": self.n_state, "n_rules": self.n_rules, "n_neighbors": self.n_neighbors,
            "n_leaders": self.n_leaders, "input_sizes": list(self.input_sizes),
            "output_sizes": list(self.output_sizes), "sz_arg": self.sz_arg,
            "sz_res": self.sz_res, "sz_iw": self.sz_iw, "sz_w": self.sz_w,
        }  # fmt: skip


@dataclass(frozen=True)
class GeneratedController:
    """Where the C code of one follower's controller lives, and what it is."""

    scenario: str
    follower: str
    index: int
    prefix: str
    function_name: str
    directory: Path
    source: Path
    header: Path
    sizes_header: Path
    manifest: Path
    function_hash: str
    alpha: float
    sizes: ControllerSizes
    reused: bool


def check_supported(scenario: Scenario) -> None:
    """Refuse the scenario knobs a per-follower C controller cannot implement.

    ``fuzzy.basis``, zero rates gamma3..gamma8 and per-follower initial states are part of
    :func:`~fodesign.symbolic.follower_controller` (or the step layer's defaults) and follow
    automatically. ``controller.leader_info: ideal`` needs every leader weighted by the hull
    weights of the whole graph, which one follower's law (its own neighbours only) has not.

    Raises
    ------
    fodesign.errors.ScenarioError
        ``controller.leader_info`` other than ``observer``.
    """
    info = scenario.controller.leader_info
    if info != "observer":
        raise ScenarioError("controller.leader_info", (
            f"expected 'observer' for generated C controllers, got {info!r} (ideal leader "
            "information is a simulation-only ablation of the symbolic controller)"))  # fmt: skip


def codegen_function(scenario: Scenario, i: int) -> ca.Function:
    """``follower_controller(scenario, i)`` renamed ``<prefix>law``, dense outputs, CSE applied.

    Same inputs, outputs and names; the instructions are the original ones with identical
    subexpressions merged (which changes no value). :func:`check_supported` first.
    """
    check_supported(scenario)
    f = follower_controller(scenario, i)
    name = symbol_prefix(scenario, i) + "law"
    ins = f.sx_in()
    outs = [ca.densify(o) for o in f.call(ins)]
    return ca.Function(name, ins, outs, list(f.name_in()), list(f.name_out()), {"cse": True})


def controller_sizes(scenario: Scenario, i: int, function: ca.Function) -> ControllerSizes:
    """Sizes of ``function`` (from :func:`codegen_function`) and of follower ``i``'s graph."""
    nb = in_neighbors(scenario, i)
    return ControllerSizes(
        n_state=scenario.n_state,
        n_rules=scenario.fuzzy.n_rules,
        n_neighbors=len(nb.followers),
        n_leaders=len(nb.leaders),
        input_sizes=tuple(int(function.nnz_in(k)) for k in range(function.n_in())),
        output_sizes=tuple(int(function.nnz_out(k)) for k in range(function.n_out())),
        sz_arg=int(function.sz_arg()),
        sz_res=int(function.sz_res()),
        sz_iw=int(function.sz_iw()),
        sz_w=int(function.sz_w()),
    )


def function_hash(function: ca.Function) -> str:
    """SHA-256 of the Function's serialization (deterministic across processes)."""
    return hashlib.sha256(function.serialize().encode()).hexdigest()


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# Function definitions whose opening brace ends the line, e.g.
# "static int casadi_f0(const casadi_real** arg, ..., int mem) {"
def _macro(prefix: str) -> str:
    return prefix.rstrip("_").upper()


def sizes_header_text(
    scenario: Scenario, i: int, prefix: str, sizes: ControllerSizes, alpha: float
) -> str:
    """Text of ``<prefix>sizes.h``: every size of follower ``i``'s controller as a macro."""
    m = _macro(prefix)
    nb = in_neighbors(scenario, i)
    fnames = [scenario.followers[j].name for j in nb.followers]
    lnames = [scenario.leaders[k].name for k in nb.leaders]
    lines = [
        f"/* Sizes of {prefix}law: scenario {scenario.name!s}, follower "
        f"{scenario.followers[i].name} (index {i}).",
        " * Generated by fodesign.codegen; do not edit. */",
        f"#ifndef {m}_SIZES_H",
        f"#define {m}_SIZES_H",
        "",
        f"#define {m}_N_STATE {sizes.n_state} /* n: states per agent */",
        f"#define {m}_N_RULES {sizes.n_rules} /* fuzzy rules r */",
        f"#define {m}_N_NEIGHBORS {sizes.n_neighbors} /* follower in-neighbours: "
        f"{', '.join(fnames) or 'none'} */",
        f"#define {m}_N_LEADERS {sizes.n_leaders} /* leaders heard: "
        f"{', '.join(lnames) or 'none'} */",
        f"#define {m}_N_CTRL_STATE {sizes.n_ctrl_state} /* observer + adaptive: n + 4 + 2 r n */",
        f"#define {m}_ALPHA {alpha!r} /* fractional order of the observer and laws */",
        f"#define {m}_N_IN {len(sizes.input_sizes)}",
        f"#define {m}_N_OUT {len(sizes.output_sizes)}",
        f"#define {m}_IN_TOTAL {sizes.n_in_total} /* values of all inputs, in order */",
        f"#define {m}_OUT_TOTAL {sizes.n_out_total} /* values of all outputs, in order */",
    ]
    off = 0
    for name, size in zip(CONTROLLER_INPUTS, sizes.input_sizes, strict=True):
        lines.append(f"#define {m}_SZ_IN_{name.upper()} {size}")
        lines.append(f"#define {m}_OFF_IN_{name.upper()} {off}")
        off += size
    off = 0
    for name, size in zip(CONTROLLER_OUTPUTS, sizes.output_sizes, strict=True):
        lines.append(f"#define {m}_SZ_OUT_{name.upper()} {size}")
        lines.append(f"#define {m}_OFF_OUT_{name.upper()} {off}")
        off += size
    lines += [
        f"/* work vectors of {prefix}law (its {prefix}law_work) */",
        f"#define {m}_SZ_ARG {sizes.sz_arg}",
        f"#define {m}_SZ_RES {sizes.sz_res}",
        f"#define {m}_SZ_IW {sizes.sz_iw}",
        f"#define {m}_SZ_W {sizes.sz_w}",
        "",
        f"#endif /* {m}_SIZES_H */",
        "",
    ]
    return "\n".join(lines)


def _manifest_ok(path: Path, expected: dict) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    keys = ("generator_version", "function_hash", "versions", "options", "prefix")
    if any(data.get(k) != expected[k] for k in keys):
        return None
    for name, digest in data.get("files", {}).items():
        f = path.parent / name
        if not f.is_file() or _sha(f) != digest:
            return None
    return data


_WORK_MACRO = re.compile(r"^#define (\w+)_SZ_(ARG|RES|IW|W) (\d+)$", re.M)


def generated_work_sizes(header_text: str, name: str) -> dict[str, int]:
    """``{"sz_arg": ..}`` from the ``<name>_SZ_*`` macros of a CasADi header.

    These are what the generated C needs (CasADi keeps scalars in locals, so ``sz_w`` is often
    0 where the Function's virtual machine needs ``Function.sz_w()``).
    """
    return {f"sz_{m.group(2).lower()}": int(m.group(3))
            for m in _WORK_MACRO.finditer(header_text) if m.group(1) == name}  # fmt: skip


def _write_sources(
    scenario: Scenario,
    i: int,
    function: ca.Function,
    directory: Path,
    prefix: str,
    sizes: ControllerSizes,
    alpha: float,
) -> tuple[dict[str, str], ControllerSizes]:
    """Run the CodeGenerator in ``directory``; return ``({file name: sha256}, sizes)``."""
    name = function.name()
    opts = dict(CODEGEN_OPTIONS, prefix=prefix + "cg")
    cg = ca.CodeGenerator(name, opts)
    cg.add(function)
    # generate() prepends its argument to the file names: a directory needs the separator
    cg.generate(str(directory) + os.sep)
    src = directory / f"{name}.c"
    src.write_text(silence_unused_parameters(src.read_text(encoding="utf-8")), encoding="utf-8")
    work = generated_work_sizes((directory / f"{name}.h").read_text(encoding="utf-8"), name)
    sizes = dataclasses.replace(sizes, **work)
    header = sizes_header_text(scenario, i, prefix, sizes, alpha)
    (directory / f"{prefix}sizes.h").write_text(header, encoding="utf-8")
    files = [f"{name}.c", f"{name}.h", f"{prefix}sizes.h"]
    return {f: _sha(directory / f) for f in files}, sizes


def generate_controller(
    scenario: Scenario,
    i: int,
    *,
    directory: str | os.PathLike | None = None,
    cache_dir: str | os.PathLike | None = None,
) -> GeneratedController:
    """Write (or reuse) the C sources of follower ``i``'s controller.

    Parameters
    ----------
    scenario : Scenario
    i : int
        0-based follower index.
    directory : path, optional
        Write the files here (e.g. an embedded package). Default: a cache entry
        ``<cache>/codegen/<prefix>law/<key>/`` whose key hashes the Function and the generator.
    cache_dir : path, optional
        Cache root when ``directory`` is not given (see :func:`cache_root`: default
        ``$FODESIGN_CACHE_DIR`` or the platform's user cache directory).

    Returns
    -------
    GeneratedController
        ``reused`` tells whether matching sources were already there.
    """
    i = _index(scenario, i, "follower")
    prefix = symbol_prefix(scenario, i)
    fun = codegen_function(scenario, i)
    fhash = function_hash(fun)
    sizes = controller_sizes(scenario, i, fun)
    alpha = float(scenario.followers[i].order)
    expected = {
        "format": 1,
        "generator_version": GENERATOR_VERSION,
        "scenario": scenario.name,
        "scenario_hash": scenario.hash,
        "follower": scenario.followers[i].name,
        "index": i,
        "prefix": prefix,
        "function": fun.name(),
        "function_hash": fhash,
        "alpha": alpha,
        # what the text depends on besides the Function (part of the cache key)
        "versions": {
            k: v for k, v in package_versions(("casadi", "fodesign")).items() if k != "python"
        },  # fmt: skip
        "options": dict(CODEGEN_OPTIONS, prefix=prefix + "cg"),
    }
    if directory is None:
        key = hashlib.sha256(
            json.dumps([expected[k] for k in ("generator_version", "function_hash", "versions",
                                              "options")], sort_keys=True).encode()
        ).hexdigest()[:16]  # fmt: skip
        target = writable_cache(cache_dir) / "codegen" / fun.name() / key
    else:
        target = Path(directory)
    manifest = target / f"{prefix}manifest.json"
    name = fun.name()

    def result(reused: bool, sizes: ControllerSizes) -> GeneratedController:
        return GeneratedController(
            scenario=scenario.name, follower=scenario.followers[i].name, index=i, prefix=prefix,
            function_name=name, directory=target, source=target / f"{name}.c",
            header=target / f"{name}.h", sizes_header=target / f"{prefix}sizes.h",
            manifest=manifest, function_hash=fhash, alpha=alpha, sizes=sizes, reused=reused,
        )  # fmt: skip

    found = _manifest_ok(manifest, expected)
    if found is not None:
        return result(True, _sizes_from(found.get("sizes"), sizes))

    # generate in a temporary sibling, moved into place on success; a concurrent reader that
    # sees a mix of old and new files rejects it (the manifest holds every file's digest)
    with staged_directory(target) as tmp:
        files, sizes = _write_sources(scenario, i, fun, tmp, prefix, sizes, alpha)
        write_json(tmp / manifest.name, dict(expected, sizes=sizes.as_dict(), files=files))
    return result(False, sizes)


def _sizes_from(data: dict | None, default: ControllerSizes) -> ControllerSizes:
    """Sizes recorded in a manifest (the generated code's work sizes), else ``default``."""
    if not isinstance(data, dict):
        return default
    try:
        got = ControllerSizes(**{**data, "input_sizes": tuple(data["input_sizes"]),
                                 "output_sizes": tuple(data["output_sizes"])})  # fmt: skip
    except (TypeError, KeyError):
        return default
    same = (got.input_sizes, got.output_sizes, got.n_neighbors, got.n_leaders) == (
        default.input_sizes,
        default.output_sizes,
        default.n_neighbors,
        default.n_leaders,
    )
    return got if same else default
