"""``make optimise case=NAME`` / ``python -m pipeline.optimise CASE``: search the DCA parameters.

The search runs over the conjugate, fit and backlash stages of the precise design only (no FEA),
evaluated in memory by :func:`pipeline.optimise.evaluate.evaluate`, with the case's ``[optimise]``
section (``casefile.schema.Optimise``; defaults if the case has none):

1. differential evolution (scipy, ``updating="deferred"``) over the searched DCA parameters in
   their ``[lo, hi]`` ranges, started with the case's own design in the population; each
   generation's evaluations run in parallel on Dask (an embedded ``LocalCluster`` of
   ``workers`` processes, or ``--scheduler ADDRESS``), the same machinery as the studies;
2. a Nelder–Mead polish (bounded) from the best design, evaluated one at a time.

Objective (minimised; ``docs/optimise.md``): ``contact`` −coverage/contact_scale; ``backlash``
spread/backlash_scale_um; ``mix`` the weighted sum of both; ``zones`` the distance
sqrt(Σ (zone bound − target)²) (deg). Constraints (every one a case key): root fillet, root land, tip thickness, tip round fit,
tip clearance near the minor axis, no interference anywhere on the cycle. A design that breaks
one scores PENALTY + the sum of its normalised violations (any feasible design beats any
infeasible one, and the less infeasible the better); a design whose evaluation fails scores
FAILED.

Every evaluation is appended to ``results/optimise/<case>/evaluations.jsonl`` as soon as it is
done, keyed by a hash of the parameters, the evaluation settings, the fixed parts of the case and
the source code. A rerun (after a kill, or with a changed objective or search setting) takes
every evaluation it meets there instead of computing it; the search is deterministic for a given
seed, so a killed run replays its finished part from the cache and continues where it stopped.

Writes ``cases/<name>_opt.toml`` (or ``--as NAME``: ``cases/NAME.toml``), the best design with its
root fillet and tip round, re-evaluated with the case's own conjugate settings; and
``results/optimise/<name>/``: ``report.json``, ``report.md``, ``history.png`` (objective per
evaluation), ``design.png`` (profile, zones and backlash of the start and the best design).
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import math
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from casefile import CaseError, case_to_dict, load_case_dict
from casefile.load import read_case_file
from casefile.output import code_version, library_versions, source_hash, write_json, write_text
from casefile.schema import SEARCH_PARAMETERS, Optimise
from pipeline.optimise.evaluate import EvalSettings, evaluate
from pipeline.optimise.objective import SEARCH_GAP_MARGIN_UM, constraints, score

ROOT = Path(__file__).resolve().parents[2]


# ----------------------------------------------------------------------------- the problem
@dataclass(frozen=True)
class Problem:
    """A resolved search: base case (raw and resolved), its [optimise] settings, the searched
    parameters with their ranges and the fixed ones with their values."""

    raw: dict
    case: object
    opt: Optimise
    names: tuple[str, ...]
    lo: np.ndarray
    hi: np.ndarray
    fixed: dict
    x0: np.ndarray

    @property
    def settings(self) -> EvalSettings:
        o = self.opt
        return EvalSettings(n_flank=o.n_flank, n_wg=o.n_wg, zone_tol_deg=o.zone_tol_deg,
                            backlash_spacing_deg=o.backlash_spacing_deg, check_step_deg=o.check_step_deg,
                            root_fillet_max=o.root_fillet_max, min_root_land=o.min_root_land,
                            tip_round=o.tip_round)

    def params(self, x) -> dict:
        """All eight DCA shape parameters for a search vector x."""
        p = dict(self.fixed)
        p.update({n: float(v) for n, v in zip(self.names, x)})
        return p

    def design(self, x):
        """The resolved case of design x (not yet geometry-checked)."""
        d = dataclasses.replace(self.case.dca, **self.params(x))
        return dataclasses.replace(self.case, dca=d)

    def fingerprint(self) -> dict:
        """What an evaluation depends on besides x: the case without [dca] shape keys and
        [optimise], the evaluation settings and the source code."""
        d = case_to_dict(self.case)
        d.pop("name", None)
        d.pop("description", None)
        d.pop("optimise", None)
        d.pop("mesh", None)
        d.pop("fea", None)
        for k in SEARCH_PARAMETERS + ("root_fillet", "tip_round"):
            d["dca"].pop(k, None)
        return {"case": d, "settings": dataclasses.asdict(self.settings), "code": evaluation_code_hash()}


def evaluation_code_hash() -> str:
    """Hash of the code an evaluation runs (``conjugate/``, ``casefile/``, ``pipeline/optimise/evaluate.py``,
    ``requirements.lock``): the
    cache survives changes to the optimiser's driver, report, tests and docs, not to the mathematics."""
    h = hashlib.sha256()
    files = sorted(p for pkg in ("conjugate", "casefile") for p in (ROOT / pkg).rglob("*.py"))
    files += [ROOT / "pipeline" / "optimise" / "evaluate.py"]
    files += [ROOT / "requirements.lock"] if (ROOT / "requirements.lock").is_file() else []
    for p in files:
        h.update(p.relative_to(ROOT).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def check_problem(case, source: str = "") -> None:
    """Cross-key rules of [optimise], before any evaluation (each a CaseError naming the key)."""
    o = case.optimise
    if o.objective == "zones" and not o.target_zones:
        raise CaseError("optimise.target_zones", [], "is required when optimise.objective = 'zones'", source)
    if o.objective == "mix" and o.weight_contact == 0 and o.weight_backlash == 0:
        raise CaseError("optimise.weight_contact", 0.0, "and optimise.weight_backlash cannot both be 0", source)
    if o.root_fillet_max < o.min_root_fillet:
        raise CaseError("optimise.root_fillet_max", o.root_fillet_max,
                        f"must be >= optimise.min_root_fillet = {o.min_root_fillet}", source)
    if not any(getattr(o, n)[0] < getattr(o, n)[1] for n in SEARCH_PARAMETERS):
        raise CaseError("optimise", "", "every parameter range is fixed (lo == hi): nothing to search", source)


def make_problem(raw: dict, source: str = "") -> Problem:
    """Validate a raw case dictionary (with or without [optimise]) into a :class:`Problem`."""
    raw = copy.deepcopy(raw)
    raw.setdefault("optimise", {})
    case = load_case_dict(raw, source)
    check_problem(case, source)
    o = case.optimise
    names = tuple(n for n in SEARCH_PARAMETERS if getattr(o, n)[0] < getattr(o, n)[1])
    fixed = {n: float(getattr(o, n)[0]) for n in SEARCH_PARAMETERS if n not in names}
    lo = np.array([getattr(o, n)[0] for n in names], float)
    hi = np.array([getattr(o, n)[1] for n in names], float)
    x0 = np.clip([getattr(case.dca, n) for n in names], lo, hi)
    return Problem(raw, case, o, names, lo, hi, fixed, x0)


# ----------------------------------------------------------------------------- evaluations
def _evaluate_task(case, settings: EvalSettings) -> dict:
    """One evaluation in a worker (or in-process): the Evaluation as a plain dict."""
    return evaluate(case, settings).to_dict()


class Cache:
    """Append-only JSON-lines store of evaluations, keyed by :meth:`key`; a torn last line (a
    killed run) is ignored when read back."""

    def __init__(self, path: Path, fingerprint: dict):
        self.path = Path(path)
        self.fp = hashlib.sha256(json.dumps(fingerprint, sort_keys=True).encode()).hexdigest()
        self.data: dict[str, dict] = {}
        if self.path.is_file():
            for line in self.path.read_text().splitlines():
                try:
                    rec = json.loads(line)
                    self.data[rec["key"]] = rec["eval"]
                except (json.JSONDecodeError, KeyError, TypeError):
                    continue
        self.loaded = len(self.data)

    def key(self, x) -> str:
        blob = json.dumps([self.fp, [float(v).hex() for v in x]])
        return hashlib.sha256(blob.encode()).hexdigest()[:24]

    def put(self, key: str, x, ev: dict) -> None:
        self.data[key] = ev
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as fh:
            fh.write(json.dumps({"key": key, "x": [float(v) for v in x], "eval": ev}) + "\n")
            fh.flush()


@dataclass
class Record:
    index: int
    phase: str
    x: list
    j: float
    feasible: bool
    cached: bool


@dataclass
class Evaluator:
    """Evaluates designs (cache first, then Dask or in-process) and keeps the history."""

    problem: Problem
    cache: Cache
    client: object = None
    progress: object = None
    phase: str = "start"
    history: list = field(default_factory=list)
    n_computed: int = 0
    compute_seconds: float = 0.0

    def _record(self, x, ev, cached):
        j, ok, _ = score(ev, self.problem.opt, self.problem.case.gear.m, SEARCH_GAP_MARGIN_UM)
        self.history.append(Record(len(self.history), self.phase, [float(v) for v in x], j, ok, cached))
        if self.progress is not None:
            best = min((r.j for r in self.history), default=math.inf)
            nf = sum(r.feasible for r in self.history)
            self.progress.set_postfix_str(f"{self.phase} best {best:.5g}, feasible {nf}/{len(self.history)}")
            self.progress.update()
        return j

    def evaluate_many(self, xs) -> list[float]:
        xs = [np.asarray(x, float) for x in xs]
        keys = [self.cache.key(x) for x in xs]
        todo = [i for i, k in enumerate(keys) if k not in self.cache.data]
        t0 = time.perf_counter()
        if todo and self.client is not None:
            from distributed import as_completed

            futs = {self.client.submit(_evaluate_task, self.problem.design(xs[i]), self.problem.settings,
                                       pure=False): i for i in todo}
            for fut in as_completed(futs):
                i = futs[fut]
                try:
                    ev = fut.result()
                except Exception as exc:   # a lost worker: the design counts as failed, not cached
                    ev = {"ok": False, "failed_step": "worker", "error": f"{type(exc).__name__}: {exc}"}
                    self.cache.data[keys[i]] = ev
                    continue
                self.cache.put(keys[i], xs[i], ev)
        else:
            for i in todo:
                self.cache.put(keys[i], xs[i], _evaluate_task(self.problem.design(xs[i]), self.problem.settings))
        if todo:
            self.n_computed += len(todo)
            self.compute_seconds += time.perf_counter() - t0
        tset = set(todo)
        return [self._record(x, self.cache.data[k], i not in tset) for i, (x, k) in enumerate(zip(xs, keys))]

    def map(self, func, iterable):
        """The ``workers`` map of scipy's differential evolution (``func`` is not needed)."""
        return self.evaluate_many(list(iterable))

    def __call__(self, x) -> float:
        return self.evaluate_many([x])[0]

    def eval_of(self, x) -> dict:
        return self.cache.data[self.cache.key(np.asarray(x, float))]


# ----------------------------------------------------------------------------- the search
def run_search(problem: Problem, results_root: Path, client=None, progress: bool = True) -> dict:
    """Differential evolution then Nelder–Mead; returns the search record (best x, history)."""
    from scipy import optimize
    from tqdm import tqdm

    o = problem.opt
    outdir = Path(results_root) / "optimise" / problem.case.name
    cache = Cache(outdir / "evaluations.jsonl", problem.fingerprint())
    n = len(problem.names)
    expect = 1 + o.popsize * n * (o.maxiter + 1) + o.polish_maxiter
    bar = tqdm(total=expect, desc=f"optimise {problem.case.name}", unit="eval", disable=not progress,
               file=sys.stderr)
    ev = Evaluator(problem, cache, client, bar)
    t0 = time.perf_counter()
    ev.phase = "start"
    ev(problem.x0)
    ev.phase = "de"
    bounds = list(zip(problem.lo, problem.hi))
    de = optimize.differential_evolution(
        lambda x: ev(x), bounds, popsize=o.popsize, maxiter=o.maxiter, tol=o.tol, rng=o.seed,
        init="latinhypercube", x0=problem.x0, updating="deferred", workers=ev.map, polish=False)
    x_best = np.asarray(de.x, float)
    j_best = float(de.fun)
    nm_out = None
    if o.polish_maxiter > 0:
        ev.phase = "polish"
        span = problem.hi - problem.lo
        simplex = np.vstack([x_best] + [np.clip(x_best + 0.02 * span * e, problem.lo, problem.hi)
                                        if x_best[i] + 0.02 * span[i] <= problem.hi[i]
                                        else x_best - 0.02 * span * e for i, e in enumerate(np.eye(n))])
        nm_out = optimize.minimize(lambda x: ev(x), x_best, method="Nelder-Mead", bounds=bounds,
                                   options={"maxfev": o.polish_maxiter, "initial_simplex": simplex,
                                            "xatol": 1e-7, "fatol": 1e-9})
        if nm_out.fun < j_best:
            x_best, j_best = np.asarray(nm_out.x, float), float(nm_out.fun)
    bar.close()
    return {"x": x_best, "j": j_best, "evaluator": ev, "cache": cache, "seconds": time.perf_counter() - t0,
            "de": {"nit": int(de.nit), "nfev": int(de.nfev), "message": str(de.message)},
            "polish": None if nm_out is None else {"nfev": int(nm_out.nfev), "message": str(nm_out.message)}}


# ----------------------------------------------------------------------------- outputs
def rounded(problem: Problem, x) -> np.ndarray:
    """The design written to the case file: lengths to 1 nm, angles to 1e-6 degree."""
    return np.array([round(float(v), 6) for v in x])


def design_raw(problem: Problem, x, name: str, ev: dict, description: str) -> dict:
    """The raw case of design x: the base case with the [dca] shape, root fillet and tip round."""
    raw = copy.deepcopy(problem.raw)
    raw["name"] = name
    raw["description"] = description
    p = problem.params(x)
    raw["dca"].pop("units", None)          # the design's lengths are mm, whatever the base file's unit
    raw["dca"].update({k: round(v, 6) for k, v in p.items()})
    raw["dca"]["root_fillet"] = math.floor(ev["mfg"]["root_fillet_mm"] * 1e6) / 1e6   # down: keeps the land
    raw["dca"]["tip_round"] = problem.opt.tip_round
    return raw


def verification_settings(problem: Problem) -> EvalSettings:
    """The evaluation with the case's own conjugate settings and the backlash stage's sampling."""
    from conjugate.backlash.sector import lattice_step_deg

    c = problem.case
    return dataclasses.replace(problem.settings, n_flank=c.conjugate.n_flank, n_wg=c.conjugate.n_wg,
                               zone_tol_deg=c.conjugate.zone_tol_deg,
                               backlash_spacing_deg=lattice_step_deg(c.gear.zf, c.gear.zc, c.backlash.step_deg),
                               check_step_deg=0.05)


def write_case(path: Path, raw: dict, header: str) -> Path:
    import tomli_w

    def fix(v):
        if isinstance(v, tuple):
            return [fix(x) for x in v]
        if isinstance(v, dict):
            return {k: fix(x) for k, x in v.items()}
        return v
    body = tomli_w.dumps(fix(raw))
    return write_text(path, "".join(f"# {ln}\n" if ln else "#\n" for ln in header.splitlines()) + body)


MAX_VERIFIED = 30   # search-feasible designs re-evaluated, best first, until one passes verification


def verify_best(problem: Problem, history: list, x_best, vs: EvalSettings, name: str):
    """The written design: the search's best, re-evaluated at the verification settings (the case's
    own grids, the backlash stage's sampling, a 0.05° continuous check). A constraint that is active
    at the optimum (typically no interference, min gap = −interference_tol) can fail there by a
    fraction of a nanometre that the search's coarser check did not see; then the next designs the
    search found feasible, best score first (distinct after rounding to 1 nm), are verified in turn,
    up to MAX_VERIFIED. Returns (x, x rounded, its verified evaluation, the rejected ones as
    [{"x", "violations"}]); if none passes, the search's best and its (infeasible) verification,
    which the report and the case file's description then say."""
    m = problem.case.gear.m
    order = [np.asarray(x_best, float)]
    seen = {tuple(rounded(problem, x_best))}
    for r in sorted((r for r in history if r.feasible), key=lambda r: r.j):
        k = tuple(rounded(problem, r.x))
        if k not in seen:
            seen.add(k)
            order.append(np.asarray(r.x, float))
    rejected, first = [], None
    for x in order[:MAX_VERIFIED]:
        xr = rounded(problem, x)
        v = evaluate(dataclasses.replace(problem.design(xr), name=name), vs).to_dict()
        first = first or (x, xr, v)
        if score(v, problem.opt, m)[1]:
            return x, xr, v, rejected
        rejected.append({"x": xr.tolist(), "violations": {k: c["violation"] for k, c in
                                                          constraints(v, problem.opt, m).items()
                                                          if c["violation"] > 0}})
    return (*first, rejected)


def optimise(case_path: str | Path, results_root: Path = ROOT / "results", cases_dir: Path = ROOT / "cases",
             as_name: str | None = None, scheduler: str | None = None, workers: int | None = None,
             serial: bool = False, progress: bool = True, client=None) -> dict:
    """The whole command: validate, search, verify, write the case file and the report."""
    case_path = Path(case_path)
    raw = read_case_file(case_path)           # CaseFileError for a file that is no case, naming it
    problem = make_problem(raw, str(case_path))
    own = None
    if client is None and not serial:
        from pipeline.run.dask import dask_client

        client, own = dask_client(scheduler, workers or problem.opt.workers)
    try:
        sr = run_search(problem, results_root, client, progress)
    finally:
        if own is not None:
            client.close()
            own.close()
        elif client is not None and scheduler:
            client.close()
    ev: Evaluator = sr["evaluator"]
    m = problem.case.gear.m
    start = ev.eval_of(problem.x0)
    best = ev.eval_of(sr["x"])
    name = as_name or f"{problem.case.name}_opt"
    vs = verification_settings(problem)
    t0 = time.perf_counter()
    x_sel, xr, verified, rejected = verify_best(problem, ev.history, sr["x"], vs, name)
    best = ev.eval_of(x_sel)
    j_search = score(best, problem.opt, m, SEARCH_GAP_MARGIN_UM)[0]
    t_ver = time.perf_counter() - t0
    start_verified = evaluate(problem.design(problem.x0), vs).to_dict()
    jv, okv, rawv = score(verified, problem.opt, m)
    o = problem.opt
    desc = (f"DCA design found by pipeline.optimise.search from {case_path.name} (objective '{o.objective}', "
            f"{'feasible' if okv else 'INFEASIBLE'} under its [optimise] constraints)")
    out_raw = design_raw(problem, xr, name, verified, desc)
    header = (f"{name}: written by `python -m pipeline.optimise {case_path.as_posix()}` ({code_version()}).\n"
              f"The [dca] shape is the best design of the search below (lengths to 1 nm); root_fillet is the\n"
              f"largest <= optimise.root_fillet_max that keeps optimise.min_root_land, tip_round = optimise.tip_round.\n"
              f"Report: results/optimise/{problem.case.name}/report.md")
    case_out = write_case(Path(cases_dir) / f"{name}.toml", out_raw, header)
    outdir = Path(results_root) / "optimise" / problem.case.name
    hist = [dataclasses.asdict(r) for r in ev.history]
    per = ev.n_computed / ev.compute_seconds if ev.compute_seconds > 0 else None
    report = {
        "case": problem.case.name, "case_file": str(case_path), "written": str(case_out), "name": name,
        "objective": o.objective, "searched": list(problem.names),
        "bounds": {n: [float(a), float(b)] for n, a, b in zip(problem.names, problem.lo, problem.hi)},
        "fixed": problem.fixed, "start_params": problem.params(problem.x0), "best_params": problem.params(xr),
        "start": {"eval": start_verified, "score": score(start_verified, o, m)[0],
                  "constraints": constraints(start_verified, o, m)},
        "best_search": {"eval": best, "score": j_search},
        "best": {"eval": verified, "score": jv, "feasible": okv, "objective_value": rawv,
                 "constraints": constraints(verified, o, m), "verify_seconds": t_ver,
                 "rejected_at_verification": rejected},
        "search": {"de": sr["de"], "polish": sr["polish"], "seconds": sr["seconds"],
                   "evaluations": len(hist), "computed": ev.n_computed, "from_cache": len(hist) - ev.n_computed,
                   "cache_entries_at_start": sr["cache"].loaded,
                   "evaluations_per_second_wall": per,
                   "workers": None if client is None and serial else (workers or o.workers),
                   "scheduler": scheduler},
        "optimise_settings": dataclasses.asdict(o), "history": hist,
        "code_version": code_version(), "source_hash": source_hash(), "libraries": library_versions(),
    }
    from pipeline.optimise.report import write_report

    write_report(report, problem, xr, outdir)
    write_json(outdir / "report.json", report)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.optimise", description=__doc__.splitlines()[0])
    ap.add_argument("case", help="case file (TOML); its [optimise] section (or the defaults) sets the search")
    ap.add_argument("--as", dest="as_name", default=None,
                    help="name of the case written (default <case>_opt): cases/NAME.toml")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster workers (default optimise.workers)")
    ap.add_argument("--serial", action="store_true", help="evaluate in this process (no Dask)")
    ap.add_argument("--results", default=str(ROOT / "results"))
    ap.add_argument("--cases", default=str(ROOT / "cases"), help="folder the case file is written to")
    args = ap.parse_args(argv)
    try:
        rep = optimise(args.case, Path(args.results), Path(args.cases), args.as_name, args.scheduler,
                       args.workers, args.serial)
    except CaseError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    b, s = rep["best"], rep["start"]
    print(f"optimise {rep['case']}: {rep['search']['evaluations']} evaluations ({rep['search']['computed']} computed, "
          f"{rep['search']['from_cache']} from cache) in {rep['search']['seconds']:.0f} s")
    print(f"  start: score {s['score']:.5g}; best: score {b['score']:.5g} ({'feasible' if b['feasible'] else 'INFEASIBLE'})")
    print(f"  -> {rep['written']}, results/optimise/{rep['case']}/report.md")
    return 0 if b["feasible"] else 1


def bench(case_path: str, n: int = 12, seed: int = 0) -> dict:
    """``make bench``: evaluations per second of :func:`pipeline.optimise.evaluate.evaluate` in one
    process, over the case's design and n random designs in the [optimise] ranges (feasible or not),
    with the time of each step."""
    raw = tomllib.loads(Path(case_path).read_text())
    problem = make_problem(raw, case_path)
    rng = np.random.default_rng(seed)
    xs = [problem.x0] + [problem.lo + rng.random(len(problem.names)) * (problem.hi - problem.lo) for _ in range(n)]
    evaluate(problem.design(xs[0]), problem.settings)   # warm-up
    steps: dict[str, list] = {}
    t0 = time.perf_counter()
    oks = 0
    for x in xs:
        ev = evaluate(problem.design(x), problem.settings)
        oks += ev.ok
        for k, v in ev.seconds.items():
            steps.setdefault(k, []).append(v)
    dt = time.perf_counter() - t0
    return {"evaluations": len(xs), "completed": oks, "seconds": dt, "evaluations_per_second": len(xs) / dt,
            "seconds_per_evaluation": dt / len(xs),
            "step_mean_seconds": {k: float(np.mean(v)) for k, v in steps.items()},
            "settings": dataclasses.asdict(problem.settings)}


if __name__ == "__main__":
    raise SystemExit(main())
