"""The import rules of docs/architecture.md, checked on source trees (every import statement,
the ones inside functions included; ``if TYPE_CHECKING:`` blocks never run and are skipped).

Pure functions of a directory, so ``test_checker.py`` can run each check on a small synthetic
tree with a planted violation and see it fail.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

#: Top-level directories of the project that are Python packages.
TOPS = ("fodesign", "lmi", "codegen")


@dataclass(frozen=True)
class Import:
    """One imported module (``target``) and, for ``from target import a, b``, the names."""

    source: str  # importing module
    target: str  # imported module (dotted, relative imports resolved)
    names: tuple[str, ...]
    line: int


def module_name(root: Path, path: Path) -> str:
    """``fodesign/fde/base.py`` -> ``fodesign.fde.base``; ``__init__.py`` names its package."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _walk(tree: ast.AST) -> Iterable[ast.AST]:
    """``ast.walk`` without the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                stack.extend(child.orelse)
            else:
                stack.append(child)


def file_imports(path: Path, module: str, is_package: bool) -> list[Import]:
    """Every import statement of one file, relative ones resolved against ``module``."""
    pkg = module if is_package else module.rpartition(".")[0]
    out: list[Import] = []
    for node in _walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.extend(Import(module, a.name, (), node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            out.append(Import(module, target, tuple(a.name for a in node.names), node.lineno))
    return out


def project_imports(root: Path, tops: Iterable[str] = TOPS) -> dict[str, list[Import]]:
    """``{module: [Import, ...]}`` for every ``.py`` file under ``root/<top>``."""
    out: dict[str, list[Import]] = {}
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            mod = module_name(root, path)
            out[mod] = file_imports(path, mod, path.name == "__init__.py")
    return out


def module_graph(imports: Mapping[str, list[Import]]) -> dict[str, set[str]]:
    """Edges between project modules: ``from pkg import sub`` counts as importing ``pkg.sub``
    when that is a module, else ``pkg``; a module's parent packages are not counted (their
    ``__init__`` runs first, which is Python's order, not a cycle of the code)."""
    modules = set(imports)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for src, items in imports.items():
        for imp in items:
            targets = [f"{imp.target}.{n}" for n in imp.names if f"{imp.target}.{n}" in modules]
            if len(targets) < len(imp.names) or not imp.names:
                targets.append(imp.target)
            for t in targets:
                # the deepest project module the dotted name is in
                while t and t not in modules:
                    t = t.rpartition(".")[0]
                if t and t != src:
                    graph[src].add(t)
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0

    def strong(v: str) -> None:
        nonlocal counter
        work = [(v, iter(sorted(graph.get(v, ()))))]
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on.add(v)
        while work:
            node, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on:
                    low[node] = min(low[node], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return sorted(out)


def package_of(
    module: str, core: Iterable[str], single: Iterable[str] = ("lmi", "codegen")
) -> str | None:
    """The package of the table a module belongs to: ``lmi``/``codegen`` whole, the
    foundation modules as ``core``, ``fodesign.cli_*`` as ``cli``, else ``fodesign.<name>``'s
    name (None: outside the project, or the ``fodesign`` package itself)."""
    parts = module.split(".")
    if parts[0] in single:
        return parts[0]
    if parts[0] != "fodesign" or len(parts) == 1:
        return None
    if parts[1].startswith("cli_"):  # a subcommand's module is part of the composition root
        return "cli"
    return "core" if parts[1] in set(core) else parts[1]


def package_graph(
    imports: Mapping[str, list[Import]], core: Iterable[str]
) -> dict[str, dict[str, set[str]]]:
    """``{importer: {imported: {importing modules}}}`` between packages of the table
    (``from fodesign import simulation`` imports the package ``simulation``)."""
    core = set(core)
    graph: dict[str, dict[str, set[str]]] = {}
    for src_mod, items in imports.items():
        src = package_of(src_mod, core)
        if src is None:
            continue
        for imp in items:
            names = [f"{imp.target}.{n}" for n in imp.names if f"{imp.target}.{n}" in imports]
            for target in {imp.target, *names}:
                dst = package_of(target, core)
                if dst is not None and dst != src:
                    graph.setdefault(src, {}).setdefault(dst, set()).add(src_mod)
    return graph


def forbidden_arrows(pkg_graph: Mapping[str, Mapping[str, set[str]]],
                     allowed: Mapping[str, set[str] | None]) -> list[str]:  # fmt: skip
    """Arrows the table does not allow: ``src -> dst (a module)``, and any arrow of a package
    the table does not list; a package allowed ``None`` may import anything."""
    bad = []
    for src, dsts in pkg_graph.items():
        if src not in allowed:
            bad.append(f"{src}: not in the table")
            continue
        may = allowed[src]
        if may is not None:
            bad.extend(f"{src} -> {d} ({sorted(m)[0]})" for d, m in dsts.items() if d not in may)
    return sorted(bad)


def private_imports(imports: Mapping[str, list[Import]], core: Iterable[str]) -> list[str]:
    """``from a.b import _name`` (or ``import a._b``) where ``a.b`` is in another package of
    the table: a private name used across a package boundary."""
    core = set(core)
    bad = []
    for src_mod, items in imports.items():
        src = package_of(src_mod, core)
        for imp in items:
            dst = package_of(imp.target, core)
            if dst is None or dst == src:
                continue
            private = [n for n in imp.names if n.startswith("_") and not n.startswith("__")]
            private += [p for p in imp.target.split(".") if p.startswith("_") and p != "__init__"]
            bad.extend(f"{src_mod}:{imp.line} takes {n!r} from {imp.target}" for n in private)
    return sorted(bad)


def long_files(root: Path, limit: int, tops: Iterable[str] = TOPS) -> dict[str, int]:
    """``{path: lines}`` of the ``.py`` files longer than ``limit`` lines."""
    out = {}
    for top in tops:
        for path in sorted((root / top).rglob("*.py")):
            n = len(path.read_text(encoding="utf-8").splitlines())
            if n > limit:
                out[str(path.relative_to(root))] = n
    return out


def allowed_from_table(markdown: str) -> tuple[set[str], dict[str, set[str] | None]]:
    """The foundation's modules and ``{package: packages it may import}`` read from the table
    "Packages and the direction of imports" of docs/architecture.md (None: anything, the rows
    that say ``everything``), closed over layers (:func:`closure`).

    A row's first cell names its package(s) in backticks; the third says what it may import:
    ``nothing of fodesign``, ``everything``/``everything above`` (not checked), or a list of
    package names (``foundation`` for the foundation, ``lmi.functions`` for ``lmi``), where
    ``never X`` parts are ignored (they restate what is not listed).
    """
    core: set[str] = set()
    allowed: dict[str, set[str]] = {}
    free: list[str] = []
    section = markdown.split("## Packages and the direction of imports", 1)[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    for row in rows:
        cells = [c.strip() for c in row.strip().strip("|").split("|")]
        names = re.findall(r"`([^`]+)`", cells[0])
        rule = cells[2].split("—")[0].split(" never ")[0]
        if names[0] == "fodesign.errors":  # the foundation row lists its modules
            core = {n.removeprefix("fodesign.") for n in names}
            allowed["core"] = set()
            continue
        pkg = names[0].removeprefix("fodesign.")
        if rule.startswith("everything"):
            free.append(pkg)
            continue
        if rule.startswith("nothing of fodesign"):
            allowed[pkg] = set()
            continue
        may = set()
        for word in re.findall(r"[A-Za-z_][A-Za-z_.]*", rule.split("(")[0]):
            if word in ("foundation", "core"):
                may.add("core")
            elif word == "only":
                continue
            else:
                may.add(word.split(".")[0])
        allowed[pkg] = may | {"core"}  # every layer may use the foundation
    return core, {**closure(allowed), **dict.fromkeys(free)}


def closure(allowed: Mapping[str, set[str]]) -> dict[str, set[str]]:
    """Layers: a package may import what the packages it may import may import."""
    out = {k: set(v) for k, v in allowed.items()}
    changed = True
    while changed:
        changed = False
        for pkg, may in out.items():
            more = set().union(*(out.get(m, set()) for m in may)) - may - {pkg}
            if more:
                may |= more
                changed = True
    return out
