"""The stages of the pipeline, in order: the one definition of the stage graph.

Each stage is the same command line the Makefile runs (``python -m <module>
CASE --out ROOT``); running them through :func:`run_stages` in a worker process
gives a study variant exactly the code path of ``make case=…``. The Makefile's stage
rules (``stages.mk``) are generated from :data:`STAGES` and :data:`COMPARE` by
``python -m pipeline.run.stages makefile > stages.mk``, each stage's prerequisites being the
repository modules its command imports (found by reading their imports);
``tests/test_stages.py`` checks that ``stages.mk`` is current.
"""
from __future__ import annotations

import contextlib
import importlib
import io
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Stage:
    """A pipeline stage: its name, the module whose ``main(argv)`` runs it, what it writes, the
    stages whose outputs it reads, and whether ``make`` runs it once per design in parallel."""

    name: str
    module: str
    outputs: tuple[str, ...]      # per method, relative to results/<case>/<method>/
    needs: tuple[str, ...] = ()
    per_method: bool = False      # make: one process per design (``--method M``), one core each
    doc: str = ""


STAGES: tuple[Stage, ...] = (
    Stage("conjugate", "conjugate", ("conjugate.json", "cs_conjugate.csv", "fs_flank.csv"),
          doc="conjugate zones and CS points of both methods"),
    Stage("profile", "conjugate.stages.profile", ("cs_profile.json", "cs_profile.csv"), ("conjugate",),
          doc="CS arc fit, tooth space, DXF"),
    Stage("backlash", "conjugate.stages.backlash", ("backlash.json",), ("profile",),
          doc="no-load backlash through the WG cycle"),
    Stage("mesh", "meshing", ("mesh/model.msh", "mesh/quality.json"), ("profile",), per_method=True,
          doc="gmsh meshes of FS, CS, cam, the designs in parallel"),
    Stage("fea", "fem", ("fea/summary.json",), ("mesh",), per_method=True,
          doc="contact FEA, the designs in parallel"),
)
NAMES = tuple(s.name for s in STAGES)
# the case-level comparison of the designs, after every stage it reads (make only; a study reads the
# per-design summaries itself)
COMPARE = Stage("compare", "pipeline.report.compare", ("comparison.json",), ("conjugate", "backlash", "fea"))


class StageFailed(RuntimeError):
    """A stage returned a non-zero status; carries its captured output."""

    def __init__(self, stage: str, code: int, output: str):
        self.stage, self.code, self.output = stage, code, output
        tail = "\n".join(output.strip().splitlines()[-15:])
        super().__init__(f"stage '{stage}' failed with status {code}:\n{tail}")


class StageNotReady(StageFailed):
    """A stage's input from an earlier stage is missing (that stage failed or never ran) or was written
    for another case; ``run`` lists the stages to run first, in order, ``path`` the input."""

    def __init__(self, stage: str, path: Path, run: list[str], why: str):
        self.stage, self.code, self.path, self.run = stage, 2, Path(path), run
        order = ", then ".join(f"'{n}'" for n in run)
        self.output = (f"stage '{stage}' cannot run: {why}; run {order} first (make {run[-1]} case=NAME runs "
                       f"{'them' if len(run) > 1 else 'it'}; from Python, pipeline.api.run(case, stages=['{stage}']) "
                       f"runs every stage before '{stage}')")
        RuntimeError.__init__(self, self.output)


def _written_hash(path: Path) -> str | None:
    """The case hash a stage's JSON records (top level or in its ``provenance``), if any."""
    import json

    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return d.get("case_hash") or (d.get("provenance") or {}).get("case_hash")


def _first_bad_input(st: Stage, case, out_root: Path) -> tuple[Path, Stage, str] | None:
    """The first input of ``st`` that is missing or stale: (path, the stage that writes it, why)."""
    from casefile import case_hash
    from casefile.cli import missing_input

    h = case_hash(case)
    by_name = {s.name: s for s in STAGES}
    for need in st.needs:
        ns = by_name[need]
        for m in case.conjugate.methods:
            d = Path(out_root) / case.name / m
            for f in ns.outputs:
                if not (d / f).is_file():
                    return d / f, ns, missing_input(d / f, need)
            j = d / next(o for o in ns.outputs if o.endswith(".json"))
            w = _written_hash(j)
            if w is not None and w != h:
                return j, ns, (f"{j} was written for another case (case hash {w}; this case's is {h}): the "
                               f"'{need}' stage failed, or was not run again, after the case changed")
    return None


def check_inputs(st: Stage, case, out_root: str | Path) -> None:
    """Raise :class:`StageNotReady` if an input of ``st`` is missing or stale, naming every stage to run
    first (the earliest stage whose inputs are fine, then the ones after it)."""
    bad = _first_bad_input(st, case, Path(out_root))
    if bad is None:
        return
    path, writer, why = bad
    run = [writer.name]
    while (up := _first_bad_input(writer, case, Path(out_root))) is not None:
        writer = up[1]
        run.insert(0, writer.name)
    raise StageNotReady(st.name, path, run, why)


def select(names: list[str] | tuple[str, ...] | None) -> tuple[Stage, ...]:
    """The stages named (in pipeline order); every stage up to the last one named is included."""
    if not names:
        return STAGES
    unknown = [n for n in names if n not in NAMES]
    if unknown:
        raise ValueError(f"unknown stage(s) {unknown}; known: {', '.join(NAMES)}")
    last = max(NAMES.index(n) for n in names)
    return STAGES[: last + 1]


def run_stage(st: Stage, case_path: str | Path, out_root: str | Path, quiet: bool = True,
              isolated: bool = False) -> float:
    """Run one stage on a case file; returns its wall time (s); raises :class:`StageFailed`.

    ``isolated``: run it as its command line ``python -m <module> CASE --out ROOT`` in a child
    process (same interpreter and environment), so that the memory it took goes back to the
    machine when it ends: a study worker that has run a fine-level FEA in-process keeps its heap
    (9 GB measured on an idle worker), which no memory lock sees. Costs the child's start and
    imports (≈ 2 s).

    Before it starts, the inputs it reads from earlier stages are checked (:func:`check_inputs`): a
    missing or stale one raises :class:`StageNotReady` naming the stages to run first."""
    from casefile import CaseError, load_case

    try:
        case = load_case(case_path)
    except CaseError:
        case = None                  # the stage itself refuses the case, with the loader's message
    if case is not None:
        check_inputs(st, case, out_root)
    if isolated:
        return _run_child(st, case_path, out_root, quiet)
    main = importlib.import_module(st.module + ".__main__" if _is_package(st.module) else st.module).main
    buf = io.StringIO()
    t0 = time.perf_counter()
    with (contextlib.redirect_stdout(buf) if quiet else contextlib.nullcontext()), \
            (contextlib.redirect_stderr(buf) if quiet else contextlib.nullcontext()):
        try:
            code = main([str(case_path), "--out", str(out_root)])
        except SystemExit as exc:  # argparse or a CLI that exits
            code = exc.code if isinstance(exc.code, int) else 1
        except Exception as exc:
            raise StageFailed(st.name, 1, buf.getvalue() + f"\n{type(exc).__name__}: {exc}") from exc
    if code:
        raise StageFailed(st.name, code, buf.getvalue())
    return time.perf_counter() - t0


def _run_child(st: Stage, case_path: str | Path, out_root: str | Path, quiet: bool) -> float:
    cmd = [sys.executable, "-m", st.module, str(Path(case_path).resolve()), "--out", str(Path(out_root).resolve())]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=quiet, text=True)
    if proc.returncode:
        raise StageFailed(st.name, proc.returncode, (proc.stdout or "") + (proc.stderr or ""))
    return time.perf_counter() - t0


def run_stages(case_path: str | Path, out_root: str | Path, stages=None, quiet: bool = True) -> dict:
    """Run the stages in order on one case file; returns per-stage wall times (s).

    Output of each stage is captured (and attached to :class:`StageFailed` on failure).
    """
    return {st.name: run_stage(st, case_path, out_root, quiet) for st in select(stages)}


# ---------------------------------------------------------------- the Makefile's stage rules
ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("casefile", "conjugate", "meshing", "fem", "pipeline")


def _is_package(name: str) -> bool:
    """Whether module ``name`` is a package (``python -m`` runs its ``__main__``)."""
    return ROOT.joinpath(*name.split("."), "__init__.py").is_file() or \
        ROOT.joinpath(*name.split("."), "__main__.py").is_file()


def _module_file(name: str) -> Path | None:
    base = ROOT.joinpath(*name.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _imports(path: Path, name: str) -> set[str]:
    """Repository modules that ``path`` (module ``name``) imports anywhere in its body."""
    import ast

    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(p for p in parts + ([base] if base else []) if p)
            mods = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for m in mods:
            if m.split(".")[0] in PACKAGES and _module_file(m) is not None:
                out.add(m)
    return out


def sources(module: str) -> list[str]:
    """Repository files (relative paths, sorted) that running ``python -m module`` can import."""
    entry = ROOT.joinpath(*module.split("."))
    start, name = (entry / "__main__.py", module + ".__main__") if entry.is_dir() else (entry.with_suffix(".py"), module)
    todo, seen, files = [(start, name)], set(), set()
    while todo:
        path, name = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        files.add(path)
        parts = name.split(".")
        for i in range(1, len(parts)):        # a package's __init__ runs on import
            init = ROOT.joinpath(*parts[:i], "__init__.py")
            if init.is_file() and init not in seen:
                todo.append((init, ".".join(parts[:i])))
        for m in _imports(path, name):
            todo.append((_module_file(m), m))
    return sorted(str(f.relative_to(ROOT)) for f in files)


def _stamp(name: str) -> str:
    return f"$(RES)/{name}.stamp"


def makefile() -> str:
    """The text of ``stages.mk``: one rule per stage and the comparison."""
    out = ["# Stage rules of the Makefile, generated from pipeline/run/stages.py:",
           "#   python -m pipeline.run.stages makefile > stages.mk",
           "# (tests/test_stages.py checks that this file is current). Needs RES, CASEFILE, PY, STAMP.", ""]
    for st in (*STAGES, COMPARE):
        var = st.name.upper() + "_SRC"
        out.append(f"{var} := " + " \\\n\t".join(sources(st.module)))
        target = "$(RES)/comparison.json" if st is COMPARE else _stamp(st.name)
        prereq = " ".join(_stamp(n) for n in st.needs)
        extra = " $(wildcard $(RES)/*/cs_profile.json)" if "profile" in st.needs else ""
        out.append(f"{target}: {prereq}{' ' if prereq else ''}$(CASEFILE) $({var}){extra} | $(STAMP)")
        cmd = f"$(PY) -m {st.module} $(CASEFILE) --out results"
        if st.per_method:    # the designs are independent: one process per design, in parallel
            out += ["\t@ms=$$($(PY) -m casefile methods $(CASEFILE)) || exit 2; pids=\"\"; for m in $$ms; do \\",
                    f"\t  {cmd} --method $$m & pids=\"$$pids $$!\"; done; \\",
                    "\t  st=0; for p in $$pids; do wait $$p || st=1; done; exit $$st",
                    "\t@touch $@"]
        elif st is COMPARE:
            out += [f"\t{cmd} > /dev/null", "\t@echo \"[compare] $(RES)/comparison.md\""]
        else:
            out += [f"\t{cmd}", "\t@touch $@"]
        if st is not COMPARE:
            out += [f".PHONY: {st.name}", f"{st.name}: $(STAMP) {target}   # {st.doc}"]
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m pipeline.run.stages")
    ap.add_argument("what", choices=("makefile", "list"))
    args = ap.parse_args(argv)
    if args.what == "makefile":
        print(makefile(), end="")
    else:
        for st in STAGES:
            print(f"{st.name:10s} python -m {st.module:26s} {st.doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
