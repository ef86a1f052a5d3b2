"""A tuning's result: :class:`TuneResult` (what :func:`fodesign.tune.tune` returns and a tune
file holds), with its :class:`TunedParameter` entries and :class:`TuneProvenance`.

JSON only through :meth:`TuneResult.as_dict` (the tune file, its keys in the order they have
always been written) and :meth:`TuneResult.from_dict` (a file checked by
:func:`fodesign.tune.files.check_tune_file`); a key this module does not know is kept in
``extra`` and written back where it was.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from fodesign.tune.draws import HORIZON, STEP
from fodesign.tune.optimiser import StoppingRule

__all__ = ["TuneProvenance", "TuneResult", "TunedParameter", "tune_result"]


def _frozen(value: object) -> object:
    """Lists as tuples (a vector gain), so the value cannot change under the result."""
    return tuple(value) if isinstance(value, list | tuple) else value


def _plain(value: object) -> object:
    """Tuples as lists (the JSON and the campaign engine's form)."""
    return list(value) if isinstance(value, tuple) else value


def _split(cls: type, doc: Mapping[str, Any]) -> tuple[dict[str, Any], Mapping[str, Any]]:
    names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
    known = {k: v for k, v in doc.items() if k in names}
    return known, dict({k: v for k, v in doc.items() if k not in names})


def _as_dict(obj: object, convert: Mapping[str, Any]) -> dict[str, Any]:
    """The fields in order (None where the file may leave a key out: left out), then ``extra``."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if f.name == "extra":
            continue
        value = getattr(obj, f.name)
        if value is None and f.metadata.get("optional"):
            continue
        out[f.name] = convert[f.name](value) if f.name in convert else value
    out.update(obj.extra)  # type: ignore[attr-defined]
    return out


def _optional(default: object = None) -> Any:
    return field(default=default, metadata={"optional": True})


@dataclass(frozen=True)
class TunedParameter:
    """One tuned coordinate (:class:`~fodesign.tune.Parameter`) with its start and result."""

    name: str
    paths: tuple[str, ...]
    lo: float
    hi: float
    log: bool | None = _optional()
    initial: float | None = None
    final: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> TunedParameter:
        known, extra = _split(cls, doc)
        return cls(**{**known, "paths": tuple(known["paths"])}, extra=extra)

    def as_dict(self) -> dict[str, Any]:
        return _as_dict(self, {"paths": list})


@dataclass(frozen=True)
class TuneProvenance:
    """Where a tune file comes from (:func:`fodesign.tune.provenance`)."""

    command: str | None
    budget: Mapping[str, Any]
    tuning_seeds: tuple[int, ...]
    optimiser: str
    optimiser_seed: int
    versions: Mapping[str, Any]
    formulation_sha256: str | None
    provisional: bool = False
    created: str | None = _optional()
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> TuneProvenance:
        known, extra = _split(cls, doc)
        return cls(**{**known, "budget": dict(known["budget"]),
                      "tuning_seeds": tuple(known["tuning_seeds"]),
                      "versions": dict(known["versions"])},
                   extra=extra)  # fmt: skip

    def as_dict(self) -> dict[str, Any]:
        return _as_dict(self, {"budget": dict, "tuning_seeds": list, "versions": dict})


def _rule(doc: Mapping[str, Any] | StoppingRule) -> StoppingRule:
    if isinstance(doc, StoppingRule):
        return doc
    return StoppingRule(int(doc["min_budget"]), int(doc["max_budget"]), rtol=doc["rtol"],
                        window=doc["window"])  # fmt: skip


@dataclass(frozen=True)
class TuneResult:
    """A controller tuned on the tuning seeds until the stopping rule stopped it.

    Attributes
    ----------
    scenario, controller : str
        What was tuned (a built-in name or file; the controller id of
        :data:`~fodesign.tune.TUNABLES`).
    gains : mapping
        ``{scenario-data path: value}`` of the best candidate (a tuple for a per-axis gain).
    objective : str
        The objective's definition (:data:`~fodesign.tune.OBJECTIVE`).
    objective_initial, objective_final : float
        Mean ``J`` over the tuning seeds at the scenario's values and at the best candidate.
    budget : int
        The rule's maximum, in simulations.
    rule : StoppingRule
    simulations, candidates : int
        Simulations spent and distinct candidates evaluated.
    converged : bool
    stop_reason : str
        ``"converged"``, ``"max_budget"`` or ``"simplex collapsed"``.
    best_so_far, history : tuple of float
        The best-so-far objective and the objective per candidate.
    blowups_on_tuning_seeds : tuple of int
        The tuning seeds where the best candidate blew up.
    tuning_seeds : tuple of int
    draws_seed : int or None
        The campaign seed of the draws (:data:`~fodesign.tune.DRAWS_SEED`).
    horizon, step : float
    optimiser : str
    parameters : tuple of TunedParameter
    provenance : TuneProvenance
    wall_time_s : float or None
    """

    scenario: str
    controller: str
    gains: Mapping[str, Any]
    objective: str
    objective_initial: float | None
    objective_final: float | None
    budget: int
    rule: StoppingRule
    simulations: int
    candidates: int
    converged: bool
    stop_reason: str
    best_so_far: tuple[float | None, ...]
    blowups_on_tuning_seeds: tuple[int, ...]
    tuning_seeds: tuple[int, ...]
    draws_seed: int | None = _optional()
    horizon: float = HORIZON
    step: float = STEP
    optimiser: str = ""
    parameters: tuple[TunedParameter, ...] = ()
    history: tuple[float | None, ...] = ()
    provenance: TuneProvenance | None = None
    wall_time_s: float | None = _optional()
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def variant(self) -> dict[str, Any]:
        """The gains as the campaign engine takes them (``{path: value}``, vectors as lists)."""
        return {k: _plain(v) for k, v in self.gains.items()}

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> TuneResult:
        """The result a tune file holds (checked by
        :func:`~fodesign.tune.files.check_tune_file`)."""
        known, extra = _split(cls, doc)
        seq = ("best_so_far", "blowups_on_tuning_seeds", "tuning_seeds", "history")
        known.update({k: tuple(known[k]) for k in seq if k in known})
        known["gains"] = {k: _frozen(v) for k, v in known["gains"].items()}
        known["rule"] = _rule(known["rule"])
        known["parameters"] = tuple(TunedParameter.from_dict(p)
                                    for p in known.get("parameters", ()))  # fmt: skip
        if known.get("provenance") is not None:
            known["provenance"] = TuneProvenance.from_dict(known["provenance"])
        return cls(**known, extra=extra)

    def as_dict(self) -> dict[str, Any]:
        """The tune file's content (JSON-ready after :func:`fodesign.tune.json_ready`)."""
        return _as_dict(self, {
            "gains": lambda g: {k: _plain(v) for k, v in g.items()},
            "rule": StoppingRule.as_dict, "best_so_far": list, "tuning_seeds": list,
            "blowups_on_tuning_seeds": list, "history": list,
            "parameters": lambda ps: [p.as_dict() for p in ps],
            "provenance": lambda p: None if p is None else p.as_dict(),
        })  # fmt: skip


def tune_result(doc: TuneResult | Mapping[str, Any]) -> TuneResult:
    """``doc`` as a :class:`TuneResult` (a tune file's parsed JSON is read)."""
    return doc if isinstance(doc, TuneResult) else TuneResult.from_dict(doc)
