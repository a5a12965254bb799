"""``toposlice batch`` (issue 14 items 1 and 2): manifests, resuming by content hash, isolated
failures, and real Dask clusters of 2 workers (resume, a failing job, a worker killed in the
middle of a job)."""

from __future__ import annotations

import csv
import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import toposlice
from toposlice.batch import THREAD_VARIABLES, expand_jobs, read_manifest, run_batch
from toposlice.cli import main
from toposlice.errors import FormatError
from conftest import circle, shared_file

BREAST = ("rtstruct", "dicompyler-breast-rtss.dcm")


def ball(path, r=5.0, planes=7):
    zs = np.linspace(-0.9 * r, 0.9 * r, planes)
    st = toposlice.ContourStack.from_slices([(z, [circle(0, 0, np.sqrt(r * r - z * z), 24)]) for z in zs])
    st.save(path)
    return path


def two_balls(path):
    zs = np.linspace(-4, 4, 5)
    st = toposlice.ContourStack.from_slices([(z, [circle(0, 0, 3, 16), circle(20, 0, 3, 16)]) for z in zs])
    st.save(path)
    return path


def write_csv(path, rows):
    cols = sorted({k for r in rows for k in r})
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    return path


def summary(out):
    with open(os.path.join(out, "summary.csv")) as f:
        return {r["job"]: r for r in csv.DictReader(f)}


# --- manifests -------------------------------------------------------------------------------


def test_manifest_rows_values_and_names(tmp_path):
    ball(tmp_path / "a.json")
    two_balls(tmp_path / "b.json")
    m = write_csv(tmp_path / "m.csv", [{"input": "a.json", "smoothing": "none", "mesh": "obj"},
                                       {"input": "a.json", "components": "1"},
                                       {"input": "b.json", "name": "pair", "genus": "0"}])
    jobs = expand_jobs(read_manifest(m), base_dir=str(tmp_path))
    assert [j.name for j in jobs] == ["a", "a-2", "pair"]
    assert jobs[0].options == {"smoothing": "none", "mesh": "obj"} and jobs[0].input == str(tmp_path / "a.json")
    assert jobs[1].options == {"components": 1} and jobs[2].options == {"genus": 0}
    assert jobs[0].outputs(str(tmp_path))["mesh"].endswith("a.obj")
    # JSON manifests: a list, or {"jobs": [...]}; defaults fill what a row does not set
    (tmp_path / "m.json").write_text(json.dumps({"jobs": [{"input": "a.json", "objective": "paper"}]}))
    (j,) = expand_jobs(read_manifest(tmp_path / "m.json"), base_dir=str(tmp_path),
                       defaults={"objective": "overlap", "smoothing": "none"})
    assert j.options == {"objective": "paper", "smoothing": "none"}


def test_all_expands_to_every_non_empty_structure():
    path = shared_file(*BREAST)
    jobs = expand_jobs([{"input": str(path), "all": True, "where": "x"}])
    expected = [i.name for i in toposlice.list_structures(path) if i.contours > 0]
    assert [j.structure for j in jobs] == expected and len(jobs) == 9
    assert len({j.name for j in jobs}) == 9
    # "structure": "all" says the same; a label volume expands to its labels
    assert [j.structure for j in expand_jobs([{"input": str(path), "structure": "all"}])] == expected
    labels = shared_file("labels", "pyradiomics-prostate-phantom-label.nrrd")
    from toposlice.io.labels import list_labels

    assert [j.label for j in expand_jobs([{"input": str(labels), "label": "all"}])] == [
        lab for lab, n in list_labels(labels) if n > 0]


@pytest.mark.parametrize("rows, message", [
    ([{"input": "a.json", "colour": "red"}], "unknown column 'colour'"),
    ([{"input": "a.json", "smoothing": "lots"}], "row 2, smoothing: 'lots' is not one of"),
    ([{"input": "a.json", "components": "0"}], "row 2, components: expected an integer of at least 1"),
    ([{"input": "a.json", "genus": "1.5"}], "genus: expected an integer"),
    ([{"input": "a.json", "search_time": "-1"}], "search_time: expected a number above 0"),
    ([{"input": "a.json", "repair": "maybe"}], "repair: expected true or false"),
    ([{"input": "missing.json"}], "row 2: no such input"),
    ([{"input": "a.json", "topology": "nofile.json"}], "topology: no such file"),
    ([{"input": "a.json", "reference": "a.json"}], "set mask too"),
    ([{"input": "a.json", "structure": "x", "label": "1"}], "not both"),
    ([{"input": "a.json", "all": "yes", "label": "1"}], "exclude each other"),
    ([{"structure": "x"}], "row 2: no input"),
])
def test_bad_manifests_name_the_row_and_the_column(tmp_path, rows, message):
    ball(tmp_path / "a.json")
    m = write_csv(tmp_path / "m.csv", rows)
    with pytest.raises(FormatError, match=message.replace("(", r"\(")):
        expand_jobs(read_manifest(m), base_dir=str(tmp_path))


def test_bad_manifest_files(tmp_path):
    with pytest.raises(FormatError, match="no such manifest"):
        read_manifest(tmp_path / "none.csv")
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(FormatError, match="empty manifest"):
        read_manifest(tmp_path / "e.csv")
    (tmp_path / "h.csv").write_text("input,structure\n")
    with pytest.raises(FormatError, match="no jobs"):
        read_manifest(tmp_path / "h.csv")
    (tmp_path / "x.json").write_text("[1, 2")
    with pytest.raises(FormatError, match="not valid JSON"):
        read_manifest(tmp_path / "x.json")
    ball(tmp_path / "stack.json")
    with pytest.raises(FormatError, match="is a contour stack, not a manifest"):
        read_manifest(tmp_path / "stack.json")
    (tmp_path / "w.csv").write_text("input\na.json,extra\n")
    with pytest.raises(FormatError, match="more values than the header"):
        read_manifest(tmp_path / "w.csv")


# --- running, serially ----------------------------------------------------------------------


def test_outputs_reports_and_resume_serial(tmp_path):
    ball(tmp_path / "a.json")
    two_balls(tmp_path / "b.json")
    m = write_csv(tmp_path / "m.csv", [{"input": "a.json", "mesh": "ply", "mask": "true", "voxel": "0.5"},
                                       {"input": "b.json", "genus": "50"},  # impossible: fails alone
                                       {"input": "b.json", "name": "pair"}])
    jobs = expand_jobs(read_manifest(m), base_dir=str(tmp_path))
    out = tmp_path / "out"
    res = run_batch(jobs, out, scheduler="serial")
    assert [r.status for r in res.results] == ["ok", "failed", "ok"] and not res.ok
    a = json.loads((out / "a.report.json").read_text())
    r = toposlice.reconstruct(toposlice.load(tmp_path / "a.json"))
    assert a["status"] == "ok" and a["volume"] == pytest.approx(r.volume) and a["components"] == 1 and a["genus"] == 0
    assert a["cavities"] == 0 and summary(out)["a"]["cavities"] == "0"
    assert a["checks"]["ok"] and a["checks"]["self_intersections"] == 0 and a["faces"] == len(r.faces)
    assert set(a["timings"]) == {"load", "reconstruct", "write", "total"}
    assert a["threads"] == {k: os.environ.get(k) for k in THREAD_VARIABLES}
    assert a["mask"]["voxels_inside"] * 0.125 == pytest.approx(r.volume, rel=0.05)
    for name in ("a.ply", "a.topology.json", "a.mask.nii.gz", "pair.stl", "pair.topology.json"):
        assert (out / name).is_file(), name
    failed = json.loads((out / "b.report.json").read_text())
    assert failed["status"] == "failed" and "genus 50" in failed["message"]
    assert not (out / "b.stl").exists()
    assert not [p for p in os.listdir(out) if p.startswith(".toposlice-")]  # no temporary left behind
    rows = summary(out)
    assert rows["a"]["status"] == "ok" and float(rows["a"]["volume"]) == pytest.approx(r.volume, rel=1e-5)
    assert rows["b"]["status"] == "failed" and rows["b"]["message"]
    # again: the done jobs are skipped, the failed one is tried again
    mtime = os.path.getmtime(out / "a.ply")
    res2 = run_batch(jobs, out, scheduler="serial")
    assert [r.status for r in res2.results] == ["skipped", "failed", "skipped"]
    assert os.path.getmtime(out / "a.ply") == mtime
    # --force redoes; a changed input or option changes the key
    assert [r.status for r in run_batch(jobs[:1], out, scheduler="serial", force=True).results] == ["ok"]
    ball(tmp_path / "a.json", r=6.0)
    jobs = expand_jobs(read_manifest(m), base_dir=str(tmp_path))
    assert run_batch(jobs[:1], out, scheduler="serial").results[0].status == "ok"
    bigger = json.loads((out / "a.report.json").read_text())["volume"]
    assert bigger > a["volume"] * 1.5
    (j,) = expand_jobs([{"input": str(tmp_path / "a.json"), "mesh": "ply", "mask": True, "voxel": 0.5,
                         "smoothing": "none"}])
    assert run_batch([j], out, scheduler="serial").results[0].status == "ok"
    # a missing output is redone
    os.unlink(out / "a.topology.json")
    assert run_batch([j], out, scheduler="serial").results[0].status == "ok"


def test_bad_run_arguments(tmp_path):
    ball(tmp_path / "a.json")
    jobs = expand_jobs([{"input": str(tmp_path / "a.json")}])
    for kw in ({"retries": -1}, {"workers": 0}, {"threads": 0}, {"scheduler": ""}):
        with pytest.raises(toposlice.ArgumentError):
            run_batch(jobs, tmp_path / "o", **kw)
    (tmp_path / "file").write_text("x")
    with pytest.raises(toposlice.ToposliceError, match="cannot create the folder"):
        run_batch(jobs, tmp_path / "file" / "sub", scheduler="serial")


def test_command_exit_codes_and_the_one_file_shortcut(tmp_path, capsys):
    ball(tmp_path / "a.json")
    out = tmp_path / "out"
    assert main(["batch", str(tmp_path / "a.json"), "--all", "--out", str(out), "--scheduler", "serial"]) == 0
    text = capsys.readouterr().out
    assert "1 job(s): 1 done" in text and (out / "a.stl").is_file()
    assert main(["batch", str(tmp_path / "a.json"), "--all", "--out", str(out), "--scheduler", "serial"]) == 0
    assert "1 already done" in capsys.readouterr().out
    m = write_csv(tmp_path / "m.csv", [{"input": "a.json"}, {"input": "a.json", "genus": "50"}])
    assert main(["batch", str(m), "--out", str(out), "--scheduler", "serial"]) == 1
    assert "1 failed" in capsys.readouterr().out
    for argv, msg in ((["batch", str(tmp_path / "a.json"), "--out", str(out)], "is a contour stack"),
                      (["batch", str(tmp_path / "none.csv"), "--out", str(out)], "no such manifest"),
                      (["batch", str(write_csv(tmp_path / "bad.csv", [{"input": "a.json", "joins": "glue"}])),
                        "--out", str(out)], "joins: 'glue' is not one of"),
                      (["batch", str(tmp_path / "a.json"), "--all", "--label", "3", "--out", str(out)],
                       "exclude each other"),
                      (["batch", str(tmp_path / "a.json"), "--all", "--out", str(out), "--force",
                        "--scheduler", "tcp://127.0.0.1:1"], "cannot connect")):
        assert main(argv) == 2, argv
        assert msg in capsys.readouterr().err


# --- on Dask ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def cluster():
    """A real local cluster of 2 worker processes, one thread each, configured as ``--scheduler
    local`` configures its own: a worker that dies fails the one job it runs at once (the
    retries are then the batch's own)."""
    distributed = pytest.importorskip("distributed")
    import dask
    import logging

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        c = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                     dashboard_address=None, silence_logs=logging.CRITICAL)
        client = distributed.Client(c, set_as_default=False)
        yield c, client
        client.close()
        c.close()


def test_local_cluster_resume_and_an_isolated_failure(tmp_path):
    pytest.importorskip("distributed")
    ball(tmp_path / "a.json")
    two_balls(tmp_path / "b.json")
    (tmp_path / "broken.json").write_text('{"slices": [')
    m = write_csv(tmp_path / "m.csv", [{"input": "a.json"}, {"input": "broken.json"},
                                       {"input": "b.json", "genus": "50"}, {"input": "b.json", "name": "pair"}])
    jobs = expand_jobs(read_manifest(m), base_dir=str(tmp_path))
    out = tmp_path / "out"
    res = run_batch(jobs, out, scheduler="local", workers=2)
    assert [r.status for r in res.results] == ["ok", "failed", "failed", "ok"]
    assert "broken.json" in res.results[1].message and "genus" in res.results[2].message
    assert res.results[0].attempts == 1  # an input error is not retried
    rep = res.results[0].report
    assert rep["threads"] == {k: "1" for k in THREAD_VARIABLES} and rep["pid"] != os.getpid()
    res2 = run_batch(jobs, out, scheduler="local", workers=2)
    assert [r.status for r in res2.results] == ["skipped", "failed", "failed", "skipped"]


def test_a_worker_killed_mid_job_fails_only_that_try(tmp_path, cluster):
    c, client = cluster
    path = shared_file(*BREAST)
    ball(tmp_path / "a.json")
    rows = [{"input": str(path), "structure": "Lt Lung", "name": f"lung{n}"} for n in range(3)]
    rows.append({"input": str(tmp_path / "a.json")})
    jobs = expand_jobs(rows)
    pids = client.run(os.getpid)
    box = {}
    t = threading.Thread(target=lambda: box.update(res=run_batch(jobs, tmp_path / "out", scheduler=c.scheduler_address,
                                                                 retries=2)))
    t.start()
    killed = None
    deadline = time.time() + 60
    while killed is None and time.time() < deadline:
        busy = [w for w, keys in client.processing().items() if any("lung" in str(k) for k in keys)]
        if busy and busy[0] in pids:
            time.sleep(0.3)  # inside the job
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed = busy[0]
        time.sleep(0.05)
    t.join(timeout=300)
    assert killed is not None and not t.is_alive()
    res = box["res"]
    assert res.ok, [(r.job.name, r.status, r.message) for r in res.results]
    assert max(r.attempts for r in res.results) == 2  # the killed job, tried again
    assert sorted(r.attempts for r in res.results) == [1, 1, 1, 2]
    vols = {r.report["volume"] for r in res.results if r.job.name.startswith("lung")}
    assert len(vols) == 1  # the retried job gives the same surface
    # and a job whose worker dies when it has no tries left is reported as failed
    jobs2 = expand_jobs([{"input": str(path), "structure": "Lt Lung", "name": "once"}])
    box.clear()
    t = threading.Thread(target=lambda: box.update(res=run_batch(jobs2, tmp_path / "out2", scheduler=c.scheduler_address,
                                                                 retries=0)))
    t.start()
    pids = client.run(os.getpid)
    deadline = time.time() + 60
    done = False
    while not done and time.time() < deadline:
        busy = [w for w, keys in client.processing().items() if keys]
        if busy and busy[0] in pids:
            time.sleep(0.3)
            os.kill(pids[busy[0]], signal.SIGKILL)
            done = True
        time.sleep(0.05)
    t.join(timeout=300)
    (only,) = box["res"].results
    assert only.status == "failed" and "worker running it died" in only.message
    assert json.loads((tmp_path / "out2" / "once.report.json").read_text())["status"] == "failed"


def test_thread_count_follows_rayon(monkeypatch):
    from toposlice.limits import thread_count

    monkeypatch.setenv("RAYON_NUM_THREADS", "1")
    assert thread_count() == 1
    monkeypatch.setenv("RAYON_NUM_THREADS", "3")
    assert thread_count() == 3
    monkeypatch.setenv("RAYON_NUM_THREADS", "lots")
    assert thread_count() >= 1
    monkeypatch.delenv("RAYON_NUM_THREADS")
    assert thread_count() == len(os.sched_getaffinity(0))


def test_without_dask_the_command_says_what_to_install(tmp_path, capsys, monkeypatch):
    import sys

    ball(tmp_path / "a.json")
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    assert main(["batch", str(tmp_path / "a.json"), "--all", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "toposlice[batch]" in err and "Traceback" not in err
    # serial needs no Dask
    assert main(["batch", str(tmp_path / "a.json"), "--all", "--out", str(tmp_path / "o"), "--scheduler", "serial"]) == 0


def test_malloc_tuning_is_reported_and_can_be_left_alone():
    """glibc's malloc keeps freed memory once toposlice is imported (Linux, glibc), unless
    TOPOSLICE_MALLOC=system; elsewhere nothing is changed and the flag says so."""
    import os
    import platform
    import subprocess
    import sys

    code = "from toposlice import _core; print(_core.MALLOC_TUNED)"
    env = dict(os.environ, TOPOSLICE_MALLOC="system")
    off = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert off.stdout.strip() == "False"
    env.pop("TOPOSLICE_MALLOC")
    on = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    glibc = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"
    assert on.stdout.strip() == str(glibc)


def test_in_background_gives_the_result_or_raises_its_error(monkeypatch):
    """toposlice.parallel.in_background: on a thread of its own, or inline on one thread; the
    result (or the error) comes back through result()."""
    from toposlice.errors import ArgumentError
    from toposlice.parallel import in_background

    def fail():
        raise ArgumentError("bad")

    for threads in ("2", "1"):
        monkeypatch.setenv("RAYON_NUM_THREADS", threads)
        assert in_background(lambda: 6 * 7).result() == 42
        with pytest.raises(ArgumentError, match="bad"):
            in_background(fail).result()


def test_in_parallel_gives_results_in_order_and_the_first_error(monkeypatch):
    """toposlice.parallel.in_parallel: the results in the jobs' order, on the pool or inline;
    ``done(n)`` for every n in order, in the calling thread; a job's error is raised (that of
    the first job in order that raised), and jobs not yet started then do not start; a job on
    a pool thread runs its own jobs inline."""
    import threading
    import time

    from toposlice.errors import ArgumentError
    from toposlice.parallel import in_parallel, on_pool_thread

    caller = threading.current_thread()
    for threads in ("3", "2", "1"):
        monkeypatch.setenv("RAYON_NUM_THREADS", threads)
        seen = []

        def done(n):
            assert threading.current_thread() is caller
            seen.append(n)

        jobs = [lambda i=i: (time.sleep(0.001 * (i % 3)), i * i)[1] for i in range(25)]
        assert in_parallel(jobs, done=done) == [i * i for i in range(25)]
        assert seen == list(range(25))
        assert in_parallel(jobs) == [i * i for i in range(25)]
        assert in_parallel([]) == []
        # nested: a pool thread runs the inner jobs itself
        nested = in_parallel([lambda i=i: (on_pool_thread("blocks"), in_parallel([lambda: i] * 5)) for i in range(6)])
        assert [r[1] for r in nested] == [[i] * 5 for i in range(6)]
        if threads != "1":
            assert all(r[0] for r in nested)
        ran = []

        def job(i):
            ran.append(i)
            if i in (3, 5):
                time.sleep(0.01 if i == 3 else 0.0)
                raise ArgumentError(f"job {i}")
            time.sleep(0.001)  # (a job that lets the failing one's thread run meanwhile)
            return i

        for with_done in (None, lambda n: None):
            ran.clear()
            with pytest.raises(ArgumentError, match="job 3"):
                in_parallel([lambda i=i: job(i) for i in range(200)], done=with_done)
            assert len(ran) < 200  # the jobs after the failure did not all start
