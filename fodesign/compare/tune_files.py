"""The fair comparison's tune files: where a report keeps them, the shipped ones
(``fodesign/tuned/``), reading and checking them before any simulation, writing them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from fodesign.atomic import write_json
from fodesign.compare.protocol import FairOptions, compared, seed_sets
from fodesign.compare.result import FairComparison, TunedArm
from fodesign.errors import FodesignError
from fodesign.tune import TuneResult, formulation_sha256, json_ready

__all__ = [
    "GATE_ASIDE", "RECORDS", "REGENERATE", "SHIPPED", "SOLVER_SENSITIVITY", "STABILITY",
    "check_tune_files",
    "display_path", "shipped_files", "shipped_path", "shipped_solver_sensitivity",
    "shipped_stability", "tune_file_digests", "tune_file_name", "tuned_from", "tuned_record",
    "write_tune_files",
]  # fmt: skip


def tuned_from(folder: str | Path, scenarios: Sequence[str]) -> dict:
    """``{(scenario, controller): file}`` of the tune files a report wrote (``tuned/``), to
    evaluate them again without tuning; a missing file is an error naming ``--tuned``."""
    from fodesign.errors import ScenarioError

    base = Path(folder)
    found = {}
    for sc in scenarios:
        for ctrl in compared():
            path = base / Path(tune_file_name(sc, ctrl)).name
            if not path.is_file():
                path = base / tune_file_name(sc, ctrl)
            if not path.is_file():
                msg = f"expected a folder with {path.name} (a report's tuned/), got {str(folder)!r}"
                raise ScenarioError("--tuned", msg)
            found[(sc, ctrl)] = str(path)
    return found


def tune_file_name(scenario: str, controller: str) -> str:
    """``tuned/<scenario>-<controller>.json``: where a report keeps its tune files."""
    return f"tuned/{Path(scenario).stem}-{controller}.json"


#: Package folder of the shipped tune files (``<scenario>-<controller>.json``, issue 21).
SHIPPED = "tuned"
#: How to make the shipped files again (their provenance records the exact command).
REGENERATE = "python benchmarks/make_tuned.py"


def shipped_path(scenario: str, controller: str):
    """The shipped tune file of ``scenario`` and ``controller`` (a package resource)."""
    from importlib import resources

    return resources.files("fodesign").joinpath(SHIPPED, f"{Path(scenario).stem}-{controller}.json")


def shipped_files(scenarios: Sequence[str]) -> dict:
    """``{(scenario, controller): path}`` of the shipped tune files (``fodesign/tuned/``); a
    missing one is an error naming ``--retune`` (tune afresh instead)."""
    from fodesign.errors import ScenarioError

    found = {}
    for sc in scenarios:
        for ctrl in compared():
            path = shipped_path(sc, ctrl)
            if not path.is_file():
                raise ScenarioError("--retune", f"expected a shipped tune file fodesign/{SHIPPED}/"
                                    f"{path.name} for {sc}, got none: run with --retune "
                                    f"(or make it: {REGENERATE})")  # fmt: skip
            found[(sc, ctrl)] = str(path)
    return found


#: How a verdict-stability record (``benchmarks/fair_stability.py``) labels
#: ``outperforms_baselines`` read from its tests alone, the convergence gate lifted (a fixed 2B
#: is never "converged" by the stopping rule).
GATE_ASIDE = "tests only, convergence gate aside"


#: The shipped record of ``benchmarks/fair_stability.py`` (``tuned/<this>``).
STABILITY = "stability.json"


def shipped_stability() -> dict | None:
    """The shipped record of ``benchmarks/fair_stability.py`` (``tuned/stability.json``)."""
    import json
    from importlib import resources

    f = resources.files("fodesign").joinpath(SHIPPED, STABILITY)
    return json.loads(f.read_text(encoding="utf-8")) if f.is_file() else None


#: The shipped record of ``benchmarks/bench_fair.py --ship`` (``tuned/<this>``).
SOLVER_SENSITIVITY = "solver_sensitivity.json"
#: The files of ``tuned/`` that are measurements about the tune files, not tune files.
RECORDS = (STABILITY, SOLVER_SENSITIVITY)


def tune_file_digests(scenarios: Sequence[str]) -> dict[str, str]:
    """``{"<scenario>/<controller>": SHA-256 of its shipped tune file}``: what a record
    measured on the shipped files names, so a record made on other files is not cited."""
    import hashlib

    return {f"{Path(sc).stem}/{ctrl}": hashlib.sha256(Path(path).read_bytes()).hexdigest()
            for (sc, ctrl), path in sorted(shipped_files(scenarios).items())}  # fmt: skip


def shipped_solver_sensitivity(path: str | Path | None = None) -> dict | None:
    """The shipped record of ``benchmarks/bench_fair.py --ship`` (``tuned/solver_sensitivity
    .json``, or ``path``: the verdicts that change between two solver paths), or None when
    there is none or it was measured on other tune files than the shipped ones (its
    ``tune_files`` digests)."""
    import json
    from importlib import resources

    f = (resources.files("fodesign").joinpath(SHIPPED, SOLVER_SENSITIVITY) if path is None
         else Path(path))  # fmt: skip
    if not f.is_file():
        return None
    rec = json.loads(f.read_text(encoding="utf-8"))
    digests = rec.get("tune_files") or {}
    scenarios = sorted({k.split("/")[0] for k in digests})
    try:
        current = tune_file_digests(scenarios)
    except FodesignError:  # a shipped file it names is gone
        return None
    return rec if digests and current == digests else None


def display_path(path: str | Path) -> str:
    """A tune file's path as the report cites it (``fodesign/tuned/...`` for a shipped one)."""
    p = Path(path)
    return f"fodesign/{SHIPPED}/{p.name}" if p.parent.name == SHIPPED and (
        p.parent.parent.name == "fodesign") else str(path)  # fmt: skip


def check_tune_files(files: dict, opts: FairOptions, field: str | None = None) -> dict:
    """Every file of ``{(scenario, controller): path}`` read once and checked before any
    simulation: :func:`fodesign.tune.files.check_tune_file` (size, strict JSON, schema, slot,
    seeds disjoint from ``opts``' evaluation seeds, gains), then the protocol (horizon, step)
    and the formulation hash. Returns ``{(scenario, controller): TuneResult}``. An error names
    ``field`` (``--tuned``) or, for a shipped file, the file itself."""
    from fodesign.errors import ScenarioError, echo
    from fodesign.tune import scenario_data
    from fodesign.tune.files import check_tune_file

    _, evaluation = seed_sets(opts)
    n_state: dict[str, int] = {}
    out = {}
    for (sc, ctrl), path in files.items():
        name = field or display_path(path)
        if sc not in n_state:
            data = scenario_data(sc)
            n_state[sc] = int(data.get("n_state", len(data["followers"][0]["initial"])))
        doc = check_tune_file(str(path), name, scenario=sc, controller=ctrl,
                              evaluation=evaluation, n_state=n_state[sc])  # fmt: skip
        lo, hi = doc["rule"]["min_budget"], doc["rule"]["max_budget"]  # schema-checked ints
        if lo > hi:  # the one rule the schema cannot state
            raise ScenarioError(name, f"{display_path(path)}: rule.min_budget: expected at most "
                                      f"rule.max_budget ({hi}), got {lo}")  # fmt: skip
        res = TuneResult.from_dict(doc)
        for key, want in (("horizon", opts.horizon), ("step", opts.step)):
            got = getattr(res, key)
            if got != want:
                raise ScenarioError(name, f"expected a file tuned with {key} {want:g}, got "
                                          f"{got!r} in {echo(str(path))}")  # fmt: skip
        want = formulation_sha256(sc, ctrl)
        got = None if res.provenance is None else res.provenance.formulation_sha256
        if got != want:
            raise ScenarioError(name, f"expected formulation_sha256 {want[:12]}... of {sc} + "
                                f"{ctrl} in {display_path(path)}, got "
                                f"{(got or 'none')[:12]}...: the scenario or the law "
                                f"changed since it was tuned; run with --retune or "
                                f"{REGENERATE}")  # fmt: skip
        out[(sc, ctrl)] = res
    return out


def write_tune_files(fc: FairComparison, folder: str | Path) -> list[Path]:
    """Write the tune files of a fair comparison under ``folder`` (their ``file``)."""
    written = []
    for per in fc.tuned.values():
        for arm in per.values():
            if not arm.file.startswith("tuned/"):
                continue  # a reused file stays where it is
            path = Path(folder) / arm.file
            write_json(path, json_ready({k: v for k, v in arm.to_json().items() if k != "file"}))
            written.append(path)
    return written


def tuned_record(res: TuneResult, source: str, file: str) -> TunedArm:
    """A tune result as the comparison records it: where it came from (``source``:
    ``"tuned"``, ``"shipped"`` or ``"tuned files"``) and its ``file``."""
    return TunedArm(res, source, file)
