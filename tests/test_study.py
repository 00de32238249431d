"""Parametric studies on a 2-worker Dask LocalCluster: results, worker loss, cache, resume."""
import json
import os
import signal
import threading
import time
from pathlib import Path

import pytest

from pipeline.studies.study import StudyError, load_study, run_study

STAGES = ["conjugate", "profile", "backlash"]   # the Dask, worker-loss and cache logic; no mesh (cost)


@pytest.fixture(scope="module")
def study_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("study")
    p = d / "t6.toml"
    p.write_text(f'''name = "t6"
base = "dca160"
stages = {json.dumps(STAGES)}
[grid]
"backlash.step_deg" = [1.5, 2.0, 3.0]
"backlash.contact_tol_um" = [0.1, 0.2]
''')
    return p


@pytest.fixture(scope="module")
def cluster():
    from distributed import Client, LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                     dashboard_address=None, env={"OMP_NUM_THREADS": "1"})
    cl = Client(c)
    yield cl
    cl.close()
    c.close()


def test_study_runs_survives_worker_loss_and_reruns_from_cache(study_file, cluster, tmp_path):
    study = load_study(study_file)
    assert len(study.variants) == 6 and study.varied == ("backlash.contact_tol_um", "backlash.step_deg")
    res_root = tmp_path / "results"
    cache = res_root / "studies" / "cache"
    out = {}
    th = threading.Thread(target=lambda: out.update(run_study(study, res_root, client=cluster, progress=False)))
    th.start()
    # kill one worker process as soon as the first variant has finished
    t0 = time.time()
    while not list(cache.glob("*/metrics.json")) and time.time() - t0 < 600:
        time.sleep(0.2)
    pids = cluster.run(os.getpid)
    os.kill(next(iter(pids.values())), signal.SIGKILL)
    th.join(timeout=1200)
    assert not th.is_alive()
    assert out["n_ok"] == 6 and out["n_failed"] == 0, out["failed"]
    table = (res_root / "studies" / "t6" / "table.csv").read_text().splitlines()
    assert len(table) == 1 + 12                       # one row per variant and design
    assert "cs_rho_convex_mm" in table[0] and "backlash_mean_um" in table[0]
    # a row holds its own variant's numbers: the stages run directly (pipeline.api) on that variant's case
    import csv

    from casefile import load_case, with_overrides
    from pipeline import api

    rows = list(csv.DictReader((res_root / "studies" / "t6" / "table.csv").open()))
    row = next(r for r in rows if float(r["backlash.step_deg"]) == 3.0 and float(r["backlash.contact_tol_um"]) == 0.2
               and r["design"] == "precise")
    base = load_case(Path(__file__).resolve().parent.parent / "cases" / "dca160.toml")
    direct = api.run(with_overrides(base, {"backlash.step_deg": 3.0, "backlash.contact_tol_um": 0.2,
                                           "conjugate.methods": ["precise"]}), stages=STAGES, out=tmp_path / "direct")
    st = direct.summaries["backlash"]["precise"]["stats"]
    assert float(row["backlash_mean_um"]) == pytest.approx(st["mean_um"], rel=1e-9)
    assert int(row["backlash_n_contact"]) == st["n_contact"]
    others = {float(r["backlash_mean_um"]) for r in rows if r["design"] == "precise" and float(r["backlash.step_deg"]) != 3.0}
    assert float(row["backlash_mean_um"]) not in others      # the step changes the sampled mean: rows are not copies
    assert (res_root / "studies" / "t6" / "backlash_step_deg.png").is_file()
    # rerun: everything from cache, nothing recomputed
    stamps = {p: p.stat().st_mtime_ns for p in cache.glob("*/metrics.json")}
    assert len(stamps) == 6
    again = run_study(study, res_root, client=cluster, progress=False)
    assert again["n_cached"] == 6
    assert {p: p.stat().st_mtime_ns for p in cache.glob("*/metrics.json")} == stamps
    # an interrupted study resumes: only the unfinished variant runs
    victim = sorted(stamps)[0]
    victim.unlink()
    third = run_study(study, res_root, client=cluster, progress=False)
    assert third["n_cached"] == 5 and third["n_ok"] == 6 and victim.is_file()


def test_failed_variant_is_reported_and_does_not_stop_others(tmp_path, cluster):
    p = tmp_path / "bad.toml"
    # w0* = 1.6 passes the loader but the profile fit / tooth space cannot be built for it,
    # or some later stage fails: either way the study reports it and finishes the others
    p.write_text('''name = "bad"
base = "dca160"
stages = ["conjugate", "profile"]
[[variants]]
"gear.w0_star" = 1.0
[[variants]]
"gear.w0_star" = 3.0
''')
    study = load_study(p)
    s = run_study(study, tmp_path / "results", client=cluster, progress=False)
    assert s["n_ok"] == 1 and s["n_failed"] == 1
    assert s["failed"][0]["variant"] == 1 and s["failed"][0]["error"]
    err = tmp_path / "results" / "studies" / "cache" / study.variants[1].key / "error.json"
    assert "traceback" in json.loads(err.read_text())


def test_bad_override_rejected_before_running(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text('name = "x"\nbase = "dca160"\n[grid]\n"gear.zc" = [161]\n')
    with pytest.raises(StudyError, match="gear.zc"):
        load_study(p)
    p.write_text('name = "x"\nbase = "dca160"\nstages = ["fea", "plot"]\n[grid]\n"gear.m" = [0.3]\n')
    with pytest.raises(StudyError, match="stages"):
        load_study(p)


def test_shipped_studies_are_valid():
    root = Path(__file__).resolve().parent.parent / "cases" / "studies"
    files = sorted(root.glob("*.toml"))
    assert any(f.stem == "w0_sweep" for f in files) and len(files) >= 2
    for f in files:
        assert len(load_study(f).variants) >= 2


def _hold(lock_dir, out, nbytes, ram):
    """Enter the large-FEA slot, record (start, end, held) and sleep inside it."""
    from pipeline.studies.study import large_fea_slot

    with large_fea_slot(nbytes, ram=ram, lock_dir=lock_dir) as held:
        t0 = time.time()
        time.sleep(0.4)
        Path(out).write_text(json.dumps([t0, time.time(), held]))


def test_large_fea_slot_serialises_only_large_variants(tmp_path):
    """Two processes asking for an FEA larger than LARGE_SHARE of the RAM run one after the other
    (their intervals inside the slot do not overlap); two small ones run at once."""
    import multiprocessing as mp

    from pipeline.studies.study import LARGE_SHARE

    ram = 1e10
    for nbytes, large in ((0.6 * ram, True), (0.9 * LARGE_SHARE * ram, False)):
        outs = [tmp_path / f"{large}-{k}.json" for k in range(2)]
        ps = [mp.get_context("fork").Process(target=_hold, args=(str(tmp_path), str(o), nbytes, ram))
              for o in outs]
        for p in ps:
            p.start()
        for p in ps:
            p.join(10)
            assert p.exitcode == 0
        (a0, a1, ha), (b0, b1, hb) = sorted(json.loads(o.read_text()) for o in outs)
        assert ha is hb is large
        assert (b0 >= a1) if large else (b0 < a1)


def test_fea_memory_estimate_counts_p2_dofs(tmp_path):
    """The DOF count behind the memory estimate, 2·(2V + T) per body, against the real P2 basis of
    a gmsh annulus (V − E + T = 0 for a ring: exact) and of a rectangle (= 1: two DOFs over)."""
    from fem import meshes
    from pipeline.studies.study import BYTES_PER_DOF, BYTES_PER_DOF_HALF, fea_memory_bytes

    for m, extra in ((meshes.ring(10.0, 12.0, 0.5), 0), (meshes.rectangle(2.0, 1.0, 0.3), 2)):
        V, T = m.mesh.nvertices, m.mesh.nelements
        assert 2 * (2 * V + T) == m.ndof + extra
    q = tmp_path / "c" / "precise" / "mesh"
    q.mkdir(parents=True)
    q.joinpath("quality.json").write_text(json.dumps({"bodies": {
        "fs": {"nodes": 10, "elements": 16}, "cs": {"nodes": 20, "elements": 30}, "cam": {"nodes": 9, "elements": 9}}}))
    assert fea_memory_bytes(tmp_path, "c", ["precise"]) == BYTES_PER_DOF * (2 * (20 + 16) + 2 * (40 + 30))
    assert fea_memory_bytes(tmp_path, "c", ["precise", "approximate"]) == 0.0   # a mesh missing: no estimate
    d = json.loads(q.joinpath("quality.json").read_text())
    q.joinpath("quality.json").write_text(json.dumps({**d, "symmetry": "half"}))   # the half-turn mesh
    assert fea_memory_bytes(tmp_path, "c", ["precise"]) == BYTES_PER_DOF_HALF * (2 * (20 + 16) + 2 * (40 + 30))
