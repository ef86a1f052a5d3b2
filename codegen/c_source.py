"""Text helpers shared by the embedded package (:mod:`codegen.embedded`) and the FMUs
(:mod:`codegen.fmu`): the C templates, exact C double literals and the version stamp.

A module of its own so that the two writers do not import each other.
"""

from __future__ import annotations

import math
from importlib import resources
from string import Template

from fodesign.versions import package_versions


def template(name: str) -> Template:
    """The template ``codegen/templates/<name>``."""
    text = resources.files("codegen").joinpath("templates", name).read_text(encoding="utf-8")
    return Template(text)


def c_double(x: float) -> str:
    """A C double literal that reads back exactly."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"value: expected a finite number, got {x!r}")
    r = repr(x)
    return r if any(ch in r for ch in ".en") else r + ".0"


def version_stamp() -> dict[str, str]:
    """``fodesign_version`` and ``casadi_version`` for the generated files' headers."""
    v = package_versions(("casadi", "fodesign"))
    return {"fodesign_version": v["fodesign"], "casadi_version": v["casadi"]}
