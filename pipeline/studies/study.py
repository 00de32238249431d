"""Parametric studies on Dask: ``make study=NAME`` (``cases/studies/NAME.toml``).

A study file names a base case and how to vary it::

    name = "w0_sweep"
    base = "dca160"                   # cases/dca160.toml
    stages = ["conjugate", "profile", "backlash", "mesh", "fea"]   # default: all
    [grid]                            # every combination (cartesian product) ...
    "gear.w0_star" = [0.95, 1.0, 1.05]
    "mesh.level" = ["coarse"]
    # ... or an explicit list instead:  [[variants]]  "gear.w0_star" = 0.9

Every variant is resolved and validated before anything runs (a bad override
stops the study with the loader's message). Each variant runs all selected
stages for both designs in one worker process, in its own directory
``results/studies/cache/<key>/``, where key = hash(resolved case, stages, code
version). A variant whose ``metrics.json`` exists is not recomputed, so a rerun
skips finished variants and an interrupted study resumes; a failed variant
writes ``error.json`` and is reported without stopping the others (it is
retried on the next run). Results: ``results/studies/NAME/table.csv`` (one row
per variant and design), ``study.json`` and PNG plots against the varied
parameters.

Scheduling: an embedded ``distributed.LocalCluster`` (processes, bound to
127.0.0.1) by default, or an existing scheduler (``scheduler=ADDRESS``), e.g. a
dask-jobqueue ``SLURMCluster``'s address on a cluster (README, "Studies").
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import hashlib
import itertools
import json
import math
import os
import sys
import time
import tomllib
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from casefile import CaseError, case_to_dict, load_case_dict
from casefile.write import set_key
from casefile.output import code_version, provenance, source_hash, write_csv, write_json, write_text

from pipeline.run import stages as stage_mod
from pipeline.run.dask import dask_client
ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Variant:
    """One resolved variant: its overrides, the raw case dict (validated) and its cache key."""

    index: int
    overrides: dict
    raw: dict
    key: str


@dataclass(frozen=True)
class Study:
    name: str
    base: str
    stages: tuple[str, ...]
    variants: tuple[Variant, ...]
    varied: tuple[str, ...]


class StudyError(ValueError):
    pass


def _set_dotted(raw: dict, dotted: str, value: Any, where: str) -> None:
    parts = dotted.split(".")
    if len(parts) == 1 and parts[0] in ("name", "description"):
        raise StudyError(f"{where}: override '{dotted}' is not allowed (the study names its variants)")
    if not isinstance(raw.get(parts[0], {}), dict):
        raise StudyError(f"{where}: override '{dotted}': '{parts[0]}' is not a section")
    try:   # section.key, in [advanced.section] for a solver or mesh-core knob (casefile.write.set_key)
        set_key(raw, dotted, value)
    except CaseError as exc:
        raise StudyError(f"{where}: {exc}") from None


def load_study(path: str | Path, cases_dir: str | Path = ROOT / "cases") -> Study:
    """Read and validate a study file; every variant's case is resolved and checked here."""
    path = Path(path)
    if not path.is_file():
        raise StudyError(f"study file {path} does not exist")
    spec = tomllib.loads(path.read_text())
    allowed = {"name", "base", "stages", "grid", "variants", "description"}
    unknown = set(spec) - allowed
    if unknown:
        raise StudyError(f"{path}: unknown study key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    name = spec.get("name", path.stem)
    base_path = Path(cases_dir) / f"{spec.get('base', '')}.toml"
    if not base_path.is_file():
        raise StudyError(f"{path}: study key 'base' = {spec.get('base')!r}: no case file {base_path}")
    base = tomllib.loads(base_path.read_text())
    stages = tuple(spec.get("stages", stage_mod.NAMES))
    try:
        stage_mod.select(stages)
    except ValueError as exc:
        raise StudyError(f"{path}: study key 'stages' = {list(stages)}: {exc}") from exc
    if ("grid" in spec) == ("variants" in spec):
        raise StudyError(f"{path}: give exactly one of [grid] (cartesian product) or [[variants]] (list)")
    if "grid" in spec:
        keys = list(spec["grid"])
        for k in keys:
            if not isinstance(spec["grid"][k], list) or not spec["grid"][k]:
                raise StudyError(f"{path}: grid key '{k}' must be a non-empty list")
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*(spec["grid"][k] for k in keys))]
    else:
        combos = [dict(v) for v in spec["variants"]]
    varied = tuple(sorted({k for c in combos for k in c if len({json.dumps(x.get(k)) for x in combos}) > 1}))
    variants = []
    for i, ov in enumerate(combos):
        raw = copy.deepcopy(base)
        for k, v in ov.items():
            _set_dotted(raw, k, v, f"{path} variant {i}")
        raw["name"] = f"{name}-{i:03d}"
        try:
            case = load_case_dict(raw, source=f"{path} variant {i} {ov}")
        except CaseError as exc:
            raise StudyError(str(exc)) from exc
        variants.append(Variant(i, ov, raw, variant_key(case, stages)))
    return Study(name, spec.get("base"), stages, tuple(variants), varied)


def variant_key(case, stages) -> str:
    """Content hash of the resolved case (without its name), the stages and the source code
    (:func:`casefile.output.source_hash`: a commit that changes only docs or tests keeps the cache)."""
    d = case_to_dict(case)
    d.pop("name", None)
    blob = json.dumps({"case": d, "stages": list(stages), "code": source_hash()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


# ----------------------------------------------------------------------------- worker side
BYTES_PER_DOF = 5.0e3   # FEA peak RSS per P2 DOF, measured on dca160 with the rounded tooth: 10.6 GB at
#                         2.22 M (default) and 20.0 GB at ≈ 4.1 M DOFs (fine): 4.8–4.9 kB, the PARDISO
#                         factor's fill with the contact couplings dominates; rounded up
BYTES_PER_DOF_HALF = 3.7e3   # the same on a half-turn mesh (its FEA solves one half): 2.24 / 7.7 / 14.0 GB at
#                              0.61 / 2.22 / 4.00 M mesh DOFs (coarse, default, fine dca160): 3.5–3.6 kB
LARGE_SHARE = 0.45      # an FEA estimated above this share of the RAM would not fit twice


def fea_memory_bytes(results: Path, case_name: str, methods) -> float:
    """Estimated peak memory (bytes) of the FEA stage of one variant, from its meshes: the designs run
    one after the other, so the largest; P2 DOFs = 2·(2V + T) per body (V vertices, T triangles,
    E ≈ V + T edges), FS and CS. 0 when a mesh's quality.json is missing."""
    need = 0.0
    for m in methods:
        q = Path(results) / case_name / m / "mesh" / "quality.json"
        if not q.is_file():
            return 0.0
        qd = json.loads(q.read_text())
        b = qd["bodies"]
        dofs = sum(2 * (2 * b[k]["nodes"] + b[k]["elements"]) for k in ("fs", "cs"))
        need = max(need, dofs * (BYTES_PER_DOF_HALF if qd.get("symmetry") == "half" else BYTES_PER_DOF))
    return need


@contextlib.contextmanager
def large_fea_slot(nbytes: float, ram: float | None = None, lock_dir: str | None = None):
    """Hold a machine-wide lock while an FEA too large to run twice at once runs (> LARGE_SHARE of
    the RAM): the study's workers then run such variants one at a time, smaller ones beside them.
    An flock on a file in the node-local temp directory: released by the OS if the worker dies,
    and per machine, which is what memory is (on a cluster each node has its own)."""
    import fcntl
    import tempfile

    ram = ram if ram is not None else os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if nbytes <= LARGE_SHARE * ram:
        yield False
        return
    path = Path(lock_dir or tempfile.gettempdir()) / f"hdfea-large-fea-{os.getuid()}.lock"
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def run_variant(raw: dict, key: str, cache_root: str, stages: tuple[str, ...]) -> dict:
    """Run (or fetch from cache) one variant; runs in a worker process. Never raises."""
    import tomli_w

    from casefile import load_case_dict as _load

    from pipeline.report.metrics import design_metrics

    vdir = Path(cache_root) / key
    done = vdir / "metrics.json"
    if done.is_file():
        out = json.loads(done.read_text())
        out["cached"] = True
        return out
    t0 = time.perf_counter()
    try:
        case = _load(raw)
        case_file = vdir / "case.toml"
        write_text(case_file, tomli_w.dumps(raw))
        times = {}
        for st in stage_mod.select(stages):
            slot = contextlib.nullcontext()
            if st.name == "fea":
                slot = large_fea_slot(fea_memory_bytes(vdir / "results", case.name, case.conjugate.methods))
            with slot:   # the FEA in a child process: its memory is the machine's again when it ends
                times[st.name] = stage_mod.run_stage(st, case_file, vdir / "results", isolated=st.name == "fea")
        rows = [design_metrics(vdir / "results", case.name, m) for m in case.conjugate.methods]
        out = {"key": key, "ok": True, "rows": rows, "stage_seconds": times,
               "seconds": time.perf_counter() - t0, "pid": os.getpid(), "provenance": provenance(case)}
        write_json(done, out)
        if (vdir / "error.json").exists():
            (vdir / "error.json").unlink()
    except Exception as exc:  # a failed variant is reported, never fatal to the study
        out = {"key": key, "ok": False, "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc(), "seconds": time.perf_counter() - t0}
        write_json(vdir / "error.json", out)
    out["cached"] = False
    return out


# ----------------------------------------------------------------------------- driver side
def run_study(study: Study, results_root: str | Path = ROOT / "results", scheduler: str | None = None,
              n_workers: int = 2, progress: bool = True, client=None) -> dict:
    """Run every variant of a study on Dask and write the table, the plots and study.json."""
    from distributed import as_completed
    from tqdm import tqdm

    results_root = Path(results_root)
    cache = results_root / "studies" / "cache"
    outdir = results_root / "studies" / study.name
    own = client is None
    cluster = None
    if own:
        client, cluster = dask_client(scheduler, n_workers)
    t0 = time.perf_counter()
    run_id = uuid.uuid4().hex[:8]   # task keys unique per run: Dask must not hand back an old result
    try:
        futs = {client.submit(run_variant, v.raw, v.key, str(cache), study.stages,
                              key=f"variant-{v.key}-{run_id}",
                              pure=False, retries=2): v for v in study.variants}
        results: dict[int, dict] = {}
        bar = tqdm(total=len(futs), desc=f"study {study.name}", unit="variant", disable=not progress,
                   file=sys.stderr)
        for fut in as_completed(futs):
            v = futs[fut]
            try:
                results[v.index] = fut.result()
            except Exception as exc:  # lost beyond retries, or a worker died repeatedly
                results[v.index] = {"key": v.key, "ok": False, "cached": False,
                                    "error": f"{type(exc).__name__}: {exc}"}
            r = results[v.index]
            bar.set_postfix_str(("cached" if r.get("cached") else "done" if r["ok"] else "FAILED")
                                + f" #{v.index}")
            bar.update()
        bar.close()
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    summary = write_study(study, results, outdir, time.perf_counter() - t0)
    if _parameters(study) == ("mesh.level",) and "fea" in study.stages and summary["n_failed"] == 0:
        from pipeline.studies.convergence import write as write_convergence

        write_convergence(outdir, results_root)  # convergence.{json,md} of a mesh-level study
    return summary


def _parameters(study: Study) -> tuple[str, ...]:
    """The varied case keys that are parameters: ``conjugate.methods`` only splits the designs
    over variants (so that they run on separate workers); every row already names its design."""
    return tuple(k for k in study.varied if k != "conjugate.methods")


def write_study(study: Study, results: dict[int, dict], outdir: Path, seconds: float) -> dict:
    rows = []
    for v in study.variants:
        r = results[v.index]
        base = {"variant": v.index, "key": v.key, **{k: v.overrides.get(k) for k in study.varied},
                "status": "ok" if r["ok"] else "failed", "cached": r.get("cached", False)}
        if r["ok"]:
            rows += [{**base, **row} for row in r["rows"]]
        else:
            rows.append({**base, "design": "", "error": r.get("error", "")})
    cols = list(dict.fromkeys(k for row in rows for k in row))
    write_csv(outdir / "table.csv", cols, [[_cell(row.get(c)) for row in rows] for c in cols])
    failed = [{"variant": v.index, "overrides": v.overrides, "error": results[v.index].get("error")}
              for v in study.variants if not results[v.index]["ok"]]
    summary = {"study": study.name, "base": study.base, "stages": list(study.stages),
               "varied": list(study.varied), "n_variants": len(study.variants),
               "n_ok": len(study.variants) - len(failed), "n_failed": len(failed),
               "n_cached": sum(bool(results[v.index].get("cached")) for v in study.variants),
               "failed": failed, "seconds": seconds, "code_version": code_version(),
               "source_hash": source_hash(),
               "variants": [{"index": v.index, "key": v.key, "overrides": v.overrides} for v in study.variants]}
    try:
        plot_study(rows, study, outdir)
    except Exception as exc:  # plots never hide the table
        summary["plot_error"] = f"{type(exc).__name__}: {exc}"
    write_json(outdir / "study.json", summary)
    return summary


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    return v


PLOT_METRICS = ("zone1_end_deg", "zone2_start_deg", "cs_rho_concave_mm", "cs_rho_convex_mm",
                "backlash_mean_um", "backlash_max_um", "load_fs_body_vm_max_mpa", "load_root_body_s1_max_mpa",
                "main_root_s1_mean_mpa", "main_peak_pressure_cv", "most_loaded_share",
                "most_loaded_root_stress_mpa", "loaded_pairs", "torsional_stiffness_nm_per_arcmin")


def plot_study(rows: list[dict], study: Study, outdir: Path) -> None:
    """One PNG per varied parameter: every available metric against it, per design (a categorical
    parameter such as ``mesh.level`` on an axis in the study's order; a parameter that only some
    variants set, such as ``cam.join_deg``, gets none); and, for up to 12 variants, ``variants.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from casefile.output import save_figure

    if len(study.variants) <= 12:   # a handful of variants: also side by side
        plot_variants(rows, study, outdir)
    for par in _parameters(study):
        vals = [r.get(par) for r in rows if r.get("status") == "ok"]
        if not vals or any(v is None for v in vals):   # set in some variants only (e.g. cam.join_deg)
            continue
        cats, prows = None, rows
        if not all(isinstance(v, (int, float)) for v in vals):
            cats = list(dict.fromkeys(str(v) for v in vals))
            prows = [{**r, par: cats.index(str(r[par]))} if str(r.get(par)) in cats else r for r in rows]
        mets = [m for m in PLOT_METRICS if any(isinstance(r.get(m), (int, float)) for r in rows)]
        if not mets:
            continue
        ncol = 2
        nrow = math.ceil(len(mets) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(10, 2.6 * nrow), squeeze=False)
        for ax, met in zip(axes.flat, mets):
            for design, mk in (("precise", "o-"), ("approximate", "s--")):
                pts = sorted((r[par], r[met]) for r in prows if r.get("design") == design
                             and isinstance(r.get(met), (int, float)) and isinstance(r.get(par), (int, float)))
                if pts:
                    ax.plot(*zip(*pts), mk, label=design)
            ax.set_xlabel(par)
            if cats:
                ax.set_xticks(range(len(cats)), cats)
            ax.set_ylabel(met)
            ax.grid(alpha=0.3)
        for ax in list(axes.flat)[len(mets):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=8)
        fig.suptitle(f"study {study.name}: metrics against {par}")
        fig.tight_layout()
        save_figure(fig, outdir / f"{par.replace('.', '_')}.png")


VARIANT_PANELS = (("backlash_mean_um", "backlash_max_um", "no-load backlash (µm): mean, max"),
                  ("cs_rho_concave_mm", "cs_rho_convex_mm", "fitted CS radii (mm): concave, convex"),
                  ("load_fs_body_vm_max_mpa", "load_root_body_s1_max_mpa",
                   "FS body (MPa): max von Mises, root σ1"),
                  ("loaded_pairs", None, "loaded tooth pairs"))


def _variant_label(overrides: dict) -> str:
    keep = {k: v for k, v in overrides.items() if k != "mesh.level"}
    return "\n".join(f"{k.split('.')[-1]}={v}" for k, v in keep.items()) or "base"


def plot_variants(rows: list[dict], study: Study, outdir: Path) -> None:
    """A list-of-variants study side by side (``variants.png``): each variant's conjugate zones (x of
    the design's own method, deg) as bars, then backlash, CS radii and FEA stresses per design
    (panels without data, e.g. before the FEA ran, are left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from casefile.output import save_figure

    ok = [r for r in rows if r.get("status") == "ok"]
    if not ok:
        return
    labels = [_variant_label(v.overrides) for v in study.variants]
    panels = [p for p in VARIANT_PANELS if any(isinstance(r.get(p[0]), (int, float)) for r in ok)]
    fig, axes = plt.subplots(1 + len(panels), 1, figsize=(max(7, 1.9 * len(labels)), 2.8 * (1 + len(panels))),
                             squeeze=False)
    designs = (("precise", "C0", -0.18), ("approximate", "C1", 0.18))
    ax = axes[0, 0]
    for design, col, off in designs:
        for r in ok:
            if r.get("design") != design:
                continue
            for k in (1, 2):
                lo, hi = r.get(f"zone{k}_start_deg"), r.get(f"zone{k}_end_deg")
                if isinstance(lo, (int, float)) and isinstance(hi, (int, float)):
                    ax.plot([r["variant"] + off] * 2, [lo, hi], color=col, lw=7, solid_capstyle="butt",
                            label=design if (k == 1 and r["variant"] == ok[0]["variant"]) else None)
    ax.set_ylabel("conjugate zones (deg)")
    ax.set_title(f"study {study.name}: zones (first two per flank), precise vs approximate design", fontsize=9)
    for ax, (m1, m2, title) in zip(axes[1:, 0], panels):
        for design, col, off in designs:
            for met, hatch, dx in ((m1, None, -0.09), (m2, "//", 0.09)):
                if met is None:
                    continue
                pts = [(r["variant"] + off + dx, r[met]) for r in ok
                       if r.get("design") == design and isinstance(r.get(met), (int, float))]
                if pts:
                    xs, ys = zip(*pts)
                    ax.bar(xs, ys, width=0.17, color=col, hatch=hatch, alpha=0.8, edgecolor="k", lw=0.4)
        ax.set_ylabel(title, fontsize=8)
    for ax in axes[:, 0]:
        ax.set_xticks(range(len(labels)), labels, fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    save_figure(fig, outdir / "variants.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipeline.studies.study", description="Run a parametric study.")
    ap.add_argument("study", help="study name (cases/studies/NAME.toml) or path")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    ap.add_argument("--results", default=str(ROOT / "results"))
    args = ap.parse_args(argv)
    p = Path(args.study)
    if not p.suffix:
        p = ROOT / "cases" / "studies" / f"{args.study}.toml"
    try:
        study = load_study(p)
    except StudyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    each = "one design each" if "conjugate.methods" in study.varied else "the case's designs each"
    print(f"study {study.name}: {len(study.variants)} variants ({each}),"
          f" stages {', '.join(study.stages)}, varied {', '.join(study.varied) or '-'}")
    s = run_study(study, args.results, scheduler=args.scheduler or None, n_workers=args.workers)
    print(f"study {study.name}: {s['n_ok']} ok ({s['n_cached']} from cache), {s['n_failed']} failed,"
          f" {s['seconds']:.1f} s -> {Path(args.results) / 'studies' / study.name / 'table.csv'}")
    for f in s["failed"]:
        print(f"  FAILED variant {f['variant']} {f['overrides']}: {f['error']}")
    return 1 if s["n_failed"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
