"""Studies on Dask: a LocalCluster of 2 worker processes gives the same tables as a serial
run (failures included), an existing scheduler works the same way, and a study killed
midway recomputes only its missing tasks when rerun."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from test_studies import OUTSIDE, tiny_spec, without_timing

from cdpr_pin.studies import DaskExecutor, run_study, spec_from_dict
from cdpr_pin.studies.executors import SINGLE_THREAD_ENV

pytestmark = pytest.mark.slow


def map_spec():
    fixed = {"shape": [6, 5, 4, 1], "chunk": 30, "measurement_bound": 0.02}
    return spec_from_dict({"kind": "sensitivity_map", "fixed": fixed,
                           "axes": {"measured": ["lengths", "swivel"]}})  # fmt: skip


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
        env=SINGLE_THREAD_ENV,
    ) as cluster:  # fmt: skip
        yield cluster


def test_local_cluster_gives_the_serial_table(tmp_path):
    spec = tiny_spec([{"label": "outside", "method": "ml_absolute", "config": OUTSIDE}], seeds=3)
    serial = run_study(spec, tmp_path / "serial", progress=False)
    parallel = run_study(spec, tmp_path / "dask", DaskExecutor(workers=2), progress=False)
    assert parallel.executor.startswith("Dask LocalCluster, 2 worker")
    assert (parallel.n_tasks, parallel.n_failed) == (9, 3)
    assert without_timing(parallel.table).equals(without_timing(serial.table))
    # every task ran in a worker process, none in this one
    assert not parallel.table["worker"].str.endswith(f":{os.getpid()}").any()


def test_existing_scheduler_map_study_matches_serial(tmp_path, cluster):
    from cdpr_pin.studies import read_points

    serial = run_study(map_spec(), tmp_path / "serial", progress=False)
    executor = DaskExecutor(scheduler=cluster.scheduler_address)
    parallel = run_study(map_spec(), tmp_path / "dask", executor, progress=False)
    assert parallel.n_tasks == 8 and parallel.ok
    assert without_timing(parallel.table).equals(without_timing(serial.table))
    assert read_points(tmp_path / "dask").equals(read_points(tmp_path / "serial"))


def test_cli_on_an_existing_scheduler(tmp_path, cluster, capsys):
    from cdpr_pin.app.cli import main

    spec = tmp_path / "map.yaml"
    spec.write_text(json.dumps(map_spec().to_dict()))
    out = tmp_path / "out"
    args = ["study", str(spec), "--out", str(out), "--scheduler", cluster.scheduler_address]
    assert main([*args, "--json", "--no-progress", "--format", "csv"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["executor"] == f"Dask cluster at {cluster.scheduler_address}"
    assert payload["run"] == 8 and (out / "results.csv").is_file()
    assert [m["measured"] for m in payload["map"]] == ["lengths", "swivel"]


def test_workers_run_blas_on_one_thread(cluster):
    from distributed import Client

    def threads():
        from threadpoolctl import threadpool_info

        return os.environ.get("OPENBLAS_NUM_THREADS"), [p["num_threads"] for p in threadpool_info()]

    with Client(cluster) as client:
        for env, counts in client.run(threads).values():
            assert env == "1" and set(counts) <= {1}


def test_bad_scheduler_address_is_a_clear_error(tmp_path):
    from cdpr_pin.exceptions import ConfigurationError

    with pytest.raises(ConfigurationError, match="cannot connect to the Dask scheduler"):
        with DaskExecutor(scheduler="tcp://127.0.0.1:9", timeout=1.0):
            pass


def _start(spec_path, out, *extra):
    cmd = [sys.executable, "-m", "cdpr_pin.app.cli", "study", str(spec_path), "--out", str(out)]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.Popen([*cmd, "--no-progress", *extra], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip


def _wait_for_checkpoints(proc, folder, count, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if folder.is_dir() and len(list(folder.glob("*.json"))) >= count:
            return
        if proc.poll() is not None:
            pytest.fail(f"study ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    pytest.fail("no checkpoints in time")


def _slow_spec(tmp_path, seeds):
    """2 x ``seeds`` tasks of ~0.15 s each (80 samples), so a kill lands midway."""
    config = {"name": "slow", "centres": [[0.0, 0.0, -1.0, 0.0]], "samples_per_swing": 80}
    variants = [{"method": m, "encoders": "absolute"} for m in ("ml_inclinometer", "ml_absolute")]
    axes = {"seed": {"range": [0, seeds]}, "variant": variants}
    spec = spec_from_dict({"name": "slow", "kind": "calibration", "fixed": {"config": config},
                           "axes": axes})  # fmt: skip
    path = tmp_path / "slow.yaml"
    path.write_text(json.dumps(spec.to_dict()))
    return spec, path


@pytest.mark.parametrize("how", ["SIGKILL serial", "SIGTERM on 2 workers"])
def test_killed_study_resumes_without_recomputing(tmp_path, how):
    spec, path = _slow_spec(tmp_path, seeds=4)
    out = tmp_path / "out"
    extra = ("--workers", "2") if "workers" in how else ()
    proc = _start(path, out, *extra)
    _wait_for_checkpoints(proc, out / "tasks", 2)
    proc.send_signal(signal.SIGKILL if "SIGKILL" in how else signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    if "SIGTERM" in how:
        assert proc.returncode == 130 and b"rerun the same command" in err
    done = {p.name: p.stat().st_mtime_ns for p in (out / "tasks").glob("*.json")}
    assert 2 <= len(done) < len(spec.tasks())
    assert not list((out / "tasks").glob(".*.tmp")) or "SIGKILL" in how
    result = run_study(spec, out, progress=False)
    assert (result.n_reused, result.n_run) == (len(done), len(spec.tasks()) - len(done))
    assert result.ok and len(result.table) == len(spec.tasks())
    for name, mtime in done.items():  # finished tasks were not written again
        assert (out / "tasks" / name).stat().st_mtime_ns == mtime
