"""The source packages' import structure: data flows one way, no import circles, no private names
imported across modules.

Read from the source text (``ast``), every import statement anywhere in a module's body counted
(also those inside functions: a circle through a deferred import is still a circle). Layer order:
casefile → conjugate → meshing → fem → pipeline; a module may import its own package and the
packages before it, and casefile may import ``conjugate.geometry`` (the tooth and cam geometry its
checks build) and nothing else of conjugate.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LAYERS = ("casefile", "conjugate", "meshing", "fem", "pipeline")
ALLOWED_UP = {("casefile", "conjugate.geometry")}


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def resolve(root: Path, name: str) -> str | None:
    """The repository module ``name`` names (a module or a package), or its longest existing prefix's
    module if ``name`` is a module's attribute (``pkg.mod.func``)."""
    parts = name.split(".")
    while parts:
        base = root.joinpath(*parts)
        if base.with_suffix(".py").is_file() or (base / "__init__.py").is_file():
            return ".".join(parts)
        parts.pop()
    return None


def imports(path: Path, root: Path) -> list[tuple[str, tuple[str, ...], int]]:
    """(module imported, names taken from it, line) of every import in ``path``, relative ones resolved."""
    me = module_name(path, root)
    pkg = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(a.name, (), node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            out.append((base, tuple(a.name for a in node.names), node.lineno))
    return out


def graph(root: Path) -> dict[str, set[str]]:
    """Repository module → repository modules it imports (a name imported from a package that is
    itself a submodule counts as that submodule)."""
    g: dict[str, set[str]] = {}
    for pkg in LAYERS:
        for path in sorted((root / pkg).rglob("*.py")):
            me = module_name(path, root)
            deps = g.setdefault(me, set())
            for mod, names, _ in imports(path, root):
                if mod.split(".")[0] not in LAYERS:
                    continue
                subs = [resolve(root, f"{mod}.{n}") for n in names]
                subs = [s for s in subs if s and s != resolve(root, mod)]
                for t in subs or [resolve(root, mod)]:
                    if t and t != me:
                        deps.add(t)
    return g


def circles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]; n[0] += 1
        stack.append(v); on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w); low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop(); on.discard(w); comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def upward(root: Path) -> list[str]:
    bad = []
    for me, deps in graph(root).items():
        mine = LAYERS.index(me.split(".")[0])
        for d in deps:
            top = d.split(".")[0]
            if LAYERS.index(top) <= mine:
                continue
            if any(me.split(".")[0] == a and (d == b or d.startswith(b + ".")) for a, b in ALLOWED_UP):
                continue
            bad.append(f"{me} imports {d}")
    return sorted(bad)


# inside conjugate: each subpackage may import the ones before it (conjugate/zoom.py, a numerical helper,
# with geometry); the stages and the package's __main__ come last
CONJUGATE_LAYERS = ("geometry", "motion", "envelope", "profile", "backlash", "stages")


def conjugate_layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in CONJUGATE_LAYERS:
        return CONJUGATE_LAYERS.index(parts[1])
    return 0 if parts[1:] == ["zoom"] else len(CONJUGATE_LAYERS)


def upward_in_conjugate(root: Path) -> list[str]:
    """Imports from a conjugate subpackage of one that comes later (geometry → … → stages)."""
    return sorted(f"{me} imports {d}" for me, deps in graph(root).items() if me.startswith("conjugate.")
                  for d in deps if d.startswith("conjugate.") and conjugate_layer(d) > conjugate_layer(me))


def private_imports(root: Path) -> list[str]:
    """``from M import _name`` where M is another module than the importing one."""
    bad = []
    for pkg in LAYERS:
        for path in sorted((root / pkg).rglob("*.py")):
            me = module_name(path, root)
            for mod, names, line in imports(path, root):
                if mod.split(".")[0] not in LAYERS:
                    continue
                for nm in names:
                    if nm.startswith("_") and not nm.startswith("__") and resolve(root, mod) != me:
                        bad.append(f"{path.relative_to(root)}:{line} imports {mod}.{nm}")
    return bad


def test_no_import_circles():
    assert circles(graph(ROOT)) == []


def test_data_flows_one_way():
    assert upward(ROOT) == []


def test_conjugate_subpackages_flow_one_way():
    assert upward_in_conjugate(ROOT) == []


def test_no_private_imports_across_modules():
    assert private_imports(ROOT) == []


def test_the_checks_can_fail(tmp_path):
    """A made-up tree with a circle through a deferred import, an upward import and a private import
    across modules: each check reports it."""
    for pkg in LAYERS:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "pipeline" / "a.py").write_text("from pipeline.b import _helper\n")
    (tmp_path / "pipeline" / "b.py").write_text("def f():\n    from .a import x\n")
    (tmp_path / "conjugate" / "c.py").write_text("import meshing.d\n")
    (tmp_path / "meshing" / "d.py").write_text("")
    (tmp_path / "casefile" / "e.py").write_text("from conjugate import c\n")
    for sub in ("geometry", "profile"):
        (tmp_path / "conjugate" / sub).mkdir()
        (tmp_path / "conjugate" / sub / "__init__.py").write_text("")
    (tmp_path / "conjugate" / "geometry" / "g.py").write_text("def f():\n    from conjugate.profile.p import t\n")
    (tmp_path / "conjugate" / "profile" / "p.py").write_text("from conjugate.geometry import g\n")
    assert circles(graph(tmp_path)) == [["conjugate.geometry.g", "conjugate.profile.p"], ["pipeline.a", "pipeline.b"]]
    assert upward_in_conjugate(tmp_path) == ["conjugate.geometry.g imports conjugate.profile.p"]
    assert upward(tmp_path) == ["casefile.e imports conjugate.c", "conjugate.c imports meshing.d"]
    assert private_imports(tmp_path) == ["pipeline/a.py:1 imports pipeline.b._helper"]


MAX_LINES = 80
SIZE_PACKAGES = ("casefile", "conjugate", "meshing", "fem", "pipeline")
REASON = "longer than 80 lines:"     # how a docstring states why its function is long


def long_functions(root: Path, packages=SIZE_PACKAGES) -> list[str]:
    """Functions (and methods) over MAX_LINES lines whose docstring gives no reason."""
    out = []
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    n = node.end_lineno - node.lineno + 1
                    if n > MAX_LINES and REASON not in (ast.get_docstring(node) or "").lower():
                        out.append(f"{path.relative_to(root)}:{node.lineno} {node.name} ({n} lines)")
    return out


def test_no_long_functions():
    assert long_functions(ROOT) == []


def test_long_function_check_can_fail(tmp_path):
    (tmp_path / "conjugate").mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_LINES))
    (tmp_path / "conjugate" / "m.py").write_text(f"def f():\n{body}\n\n\ndef g():\n    '''Longer than 80 lines: "
                                                 f"one table.'''\n{body}\n")
    assert long_functions(tmp_path, ("conjugate",)) == [f"conjugate/m.py:1 f ({MAX_LINES + 1} lines)"]
