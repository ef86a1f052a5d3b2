"""Tune files given to the fair comparison (``--tuned``, the shipped ones), read with limits and
checked before any simulation (issue 25, class 13): size, strict JSON, depth, the schema,
seeds, the controller of the slot and the gains (:data:`fodesign.tune.TUNABLES`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from fodesign.errors import ScenarioError, choices, echo
from fodesign.tune import TUNABLES, Parameter, controller_id

__all__ = ["MAX_TUNE_FILE_BYTES", "MAX_TUNE_FILE_DEPTH", "check_tune_file"]

#: Largest tune file read (the shipped ones are under 10 KB).
MAX_TUNE_FILE_BYTES = 2**20
#: Deepest nesting of a tune file (the schema's deepest value is at depth 4).
MAX_TUNE_FILE_DEPTH = 16


def _depth(doc: object) -> int:
    """Nesting depth of parsed JSON, without recursion."""
    deepest, stack = 0, [(doc, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_TUNE_FILE_DEPTH:
            break
        if isinstance(node, dict):
            stack.extend((v, d + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, d + 1) for v in node)
    return deepest


class _NotJson(ValueError):
    """``NaN`` / ``Infinity`` in a file: Python's json reads them, JSON has no such number."""


def _not_json(constant: str) -> float:
    raise _NotJson(constant)


def _schema_message(err) -> str:
    """``key.path: expected ..., got ...`` of a jsonschema error, echoing the value capped (its
    own message repeats the whole instance)."""
    where = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in err.absolute_path)
    where = where.lstrip(".") or "the file"
    rule, want = err.validator, err.validator_value
    if rule == "required":
        missing = [k for k in want if isinstance(err.instance, dict) and k not in err.instance]
        return f"{where}: expected the keys {choices(missing)}, got none"
    words = {"type": "a value of type {}", "minimum": "a number >= {}",
             "maximum": "a number <= {}", "exclusiveMinimum": "a number > {}",
             "exclusiveMaximum": "a number < {}", "minItems": "at least {} item(s)",
             "minProperties": "at least {} key(s)", "minLength": "at least {} characters",
             "pattern": "text matching {}"}  # fmt: skip
    if rule == "enum":
        expected = f"one of {choices(want)}"
    else:
        expected = words.get(rule, rule + " {}").format(echo(want))
    return f"{where}: expected {expected}, got {echo(err.instance)}"


def check_tune_file(path: str, field: str, *, scenario: str, controller: str,
                    evaluation: Sequence[int], n_state: int) -> dict:  # fmt: skip
    """A tune file given to the fair comparison, read and checked before any simulation.

    Read with a size limit (:data:`MAX_TUNE_FILE_BYTES`) as strict JSON (``NaN`` is refused),
    nested at most :data:`MAX_TUNE_FILE_DEPTH` deep, validated by
    ``fodesign/schemas/tune.schema.json``, then: its ``controller`` is the slot's
    ``controller``, its tuning seeds are distinct integer draw indices that share none of the
    ``evaluation`` seeds (the protocol's one invariant, issue 13), and its ``gains`` are exactly
    the controller's tuned paths (:data:`TUNABLES`), each a finite number in the tuner's range
    (a list of ``n_state`` of them for a per-axis gain).

    Returns
    -------
    dict
        The file's content.

    Raises
    ------
    ScenarioError
        On ``field`` (``--tuned``, or the shipped file), the message naming the file and the key.
    """
    import json
    from importlib import resources

    import jsonschema

    from fodesign.atomic import read_input

    shown = _shown_file(path)

    def bad(message: str) -> ScenarioError:
        return ScenarioError(field, f"{shown}: {message}")

    text = read_input(path, field, limit=MAX_TUNE_FILE_BYTES, what="tune file")
    try:
        doc = json.loads(text, parse_constant=_not_json)
    except RecursionError:
        raise bad(f"expected JSON nested at most {MAX_TUNE_FILE_DEPTH} deep, got deeper") from None
    except _NotJson as exc:
        raise bad(f"expected finite JSON numbers, got {exc} (not a JSON number)") from None
    except ValueError as exc:  # JSONDecodeError
        raise bad(f"expected a tune file (strict JSON), got {echo(str(exc), 120)}") from None
    if _depth(doc) > MAX_TUNE_FILE_DEPTH:
        raise bad(f"expected JSON nested at most {MAX_TUNE_FILE_DEPTH} deep, got deeper")
    if not isinstance(doc, dict):
        raise bad(f"expected a JSON object (a tune file), got {echo(doc)}")
    seeds = doc.get("tuning_seeds")
    if isinstance(seeds, list):  # before the schema: the invariant gets its own message
        for k, s in enumerate(seeds):
            if isinstance(s, bool) or not isinstance(s, int):
                raise bad(f"tuning_seeds[{k}]: expected an integer draw index, got {echo(s)}")
        shared = sorted(set(seeds) & set(evaluation))
        if shared:
            raise bad(
                f"tuning_seeds: expected none of the evaluation seeds {min(evaluation)}.."
                f"{max(evaluation)}, got {choices(shared)}: tuned on held-out data"
            )
        if len(set(seeds)) != len(seeds):
            raise bad(f"tuning_seeds: expected distinct draw indices, got {choices(seeds)}")
    schema = json.loads(resources.files("fodesign").joinpath("schemas", "tune.schema.json")
                        .read_text(encoding="utf-8"))  # fmt: skip
    validator = jsonschema.Draft202012Validator(schema)
    err = jsonschema.exceptions.best_match(validator.iter_errors(doc))
    if err is not None:
        raise bad(_schema_message(err))
    ctrl = controller_id(controller)
    if doc["controller"] != ctrl:
        got = TUNABLES.entry(doc["controller"]).display
        raise bad(f"controller: expected a file of the {TUNABLES.entry(ctrl).display} "
                  f"controller ({ctrl}), got one of {got} ({doc['controller']})")  # fmt: skip
    _check_gains(doc["gains"], TUNABLES.get(ctrl)(n_state), n_state, bad)
    return doc


def _shown_file(path: str, limit: int = 60) -> str:
    text = str(path)
    return text if len(text) <= limit else "..." + text[-(limit - 3) :]


def _check_gains(gains: dict, params: Sequence[Parameter], n: int, bad) -> None:
    """Every tuned path present, nothing else, each value finite and in the tuner's range."""
    want: dict[str, list[Parameter]] = {}
    for p in params:
        for path in p.paths:
            want.setdefault(path, []).append(p)
    extra = [k for k in gains if k not in want]
    if extra:
        raise bad(f"gains: expected only the paths {choices(list(want))}, got {choices(extra)}")
    missing = [k for k in want if k not in gains]
    if missing:
        raise bad(f"gains: expected the paths {choices(missing)}, got none")
    for path, ps in want.items():
        value = gains[path]
        vector = ps[0].index is not None
        ok_shape = (isinstance(value, list) and len(value) == n) if vector else True
        entries = value if vector and isinstance(value, list) else [value]
        finite = all(isinstance(v, int | float) and not isinstance(v, bool)
                     and math.isfinite(v) for v in entries)  # fmt: skip
        if not (ok_shape and finite):
            what = f"a list of {n} finite numbers (n_state)" if vector else "a finite number"
            raise bad(f"gains.{path}: expected {what}, got {echo(value)}")
        for p in ps:
            v = float(entries[p.index] if vector else entries[0])
            slack = 1e-9 * p.hi  # the tuner's own values sit on the bounds up to rounding
            if not p.lo - slack <= v <= p.hi + slack:
                where = f"gains.{path}" + (f"[{p.index}]" if vector else "")
                raise bad(f"{where}: expected a number in [{p.lo:g}, {p.hi:g}] (the tuner's "
                          f"range of {p.name}), got {v:.6g}")  # fmt: skip
