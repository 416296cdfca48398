"""Studies on Dask: a reduced docs calibration study serially and on a local cluster, and a
1e6-point sensitivity map on the cluster with bounded memory per worker.

1. The shipped ``calibration_study`` spec reduced to ``--configs`` x ``--seeds`` (all 7
   method variants), run serially in-process (the baseline) and on a ``LocalCluster`` of
   ``--workers`` processes; wall times, speed-up, and whether the two tables are identical
   (every column but the run columns: timings, worker, traceback).
2. The shipped ``sensitivity_map`` spec (1e6 grid points in chunks of 20,000) on the
   cluster: wall time, peak RSS of every worker process; baseline measured in the same run:
   the unchunked ``static_workspace`` + ``sensitivity_map`` of the same grid in one process
   (``--no-baseline`` skips it).

The machine's load average (``os.getloadavg``) is reported next to every figure: other jobs
on a shared machine lower the speed-up.

Run: ``python benchmarks/bench_studies.py [--workers 2] [--configs A B] [--seeds 3]
[--points 1000000]`` (writes results/studies.{json,md}).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import write_report

from cdpr_pin.studies import (
    RUN_COLUMNS,
    DaskExecutor,
    SerialExecutor,
    load_spec,
    run_study,
    spec_from_dict,
)

BASELINE = """
import resource, sys, time
import cdpr_pin
from cdpr_pin.sensitivity import sensitivity_map
from cdpr_pin.statics import static_workspace, workspace_grid
shape = tuple(int(s) for s in sys.argv[1:])
robot = cdpr_pin.embedded_robot("thesis")
t0 = time.perf_counter()
ws = static_workspace(robot, workspace_grid(robot, shape=shape))
smap = sensitivity_map(robot, ws, "lengths", measurement_bound=0.02, tilt_bound=0.0034906585)
print(time.perf_counter() - t0, len(smap), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def calibration_spec(configs, seeds):
    data = load_spec("calibration_study").to_dict()
    data["axes"]["config"] = list(configs)
    data["axes"]["seed"] = list(range(seeds))
    return spec_from_dict(data, source="calibration_study (reduced)")


def timed_study(spec, out, executor):
    before = load()
    t0 = time.perf_counter()
    result = run_study(spec, out, executor, progress=False)
    return result, time.perf_counter() - t0, before, load()


def calibration_part(args, work: Path) -> dict:
    spec = calibration_spec(args.configs, args.seeds)
    serial, t_serial, l0, l1 = timed_study(spec, work / "serial", SerialExecutor())
    executor = MeasuredDask(workers=args.workers)
    cluster, t_cluster, l2, l3 = timed_study(spec, work / "cluster", executor)

    def core(t):
        return t.drop(columns=[c for c in RUN_COLUMNS if c in t])

    return {
        "tasks": serial.n_tasks,
        "configs": list(args.configs),
        "seeds": args.seeds,
        "failed": [serial.n_failed, cluster.n_failed],
        "serial_s": t_serial,
        "cluster_s": t_cluster,
        "cluster_startup_s": executor.startup_s,
        "speedup": t_serial / t_cluster,
        "speedup_without_startup": t_serial / (t_cluster - executor.startup_s),
        "identical_tables": bool(core(serial.table).equals(core(cluster.table))),
        "task_cpu_s": [float(serial.table["cpu_s"].sum()), float(cluster.table["cpu_s"].sum())],
        "load_serial": [l0, l1],
        "load_cluster": [l2, l3],
    }


def worker_peak_rss(executor) -> dict:
    """Peak RSS [MB] of every worker process of the executor's cluster."""

    def peak():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    return {addr: round(mb, 1) for addr, mb in executor.client.run(peak).items()}


class MeasuredDask(DaskExecutor):
    """A DaskExecutor that records its start-up time and its workers' peak RSS."""

    def __enter__(self):
        t0 = time.perf_counter()
        super().__enter__()
        self.startup_s = time.perf_counter() - t0
        return self

    def __exit__(self, *exc):
        self.peak_rss_mb = worker_peak_rss(self)
        return super().__exit__(*exc)


def map_part(args, work: Path) -> dict:
    data = load_spec("sensitivity_map").to_dict()
    side = round(args.points ** (1 / 3))
    data["fixed"]["shape"] = [side, side, side, 1]
    data["fixed"]["chunk"] = args.chunk
    spec = spec_from_dict(data, source="sensitivity_map")
    executor = MeasuredDask(workers=args.workers)
    result, seconds, l0, l1 = timed_study(spec, work / "map", executor)
    out = {
        "points": side**3,
        "chunk": args.chunk,
        "chunks": result.n_tasks,
        "failed": result.n_failed,
        "feasible": int(result.table["feasible"].sum()),
        "task_cpu_s": float(result.table["cpu_s"].sum()),
        "cluster_s": seconds,
        "cluster_startup_s": executor.startup_s,
        "worker_peak_rss_mb": executor.peak_rss_mb,
        "load": [l0, l1],
    }
    if not args.no_baseline:
        before = load()
        proc = subprocess.run([sys.executable, "-c", BASELINE, *map(str, (side, side, side, 1))],
                              capture_output=True, text=True, check=True,
                              env={**os.environ, "OMP_NUM_THREADS": "1",
                                   "OPENBLAS_NUM_THREADS": "1"})  # fmt: skip
        t, n, rss_kb = proc.stdout.split()
        out["baseline"] = {"seconds": float(t), "mapped": int(n), "peak_rss_mb": int(rss_kb) / 1024,
                           "load": [before, load()]}  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--configs", nargs="+", default=["A", "B"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--chunk", type=int, default=20_000)
    ap.add_argument("--no-baseline", action="store_true", help="skip the unchunked map")
    ap.add_argument("--skip-map", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        calib = calibration_part(args, Path(tmp))
        smap = None if args.skip_map else map_part(args, Path(tmp))
    cpu = calib["task_cpu_s"]
    rows = [
        ("calibration study, serial", f"{calib['tasks']} tasks", f"{calib['serial_s']:.1f} s",
         f"1.00x (baseline); task CPU {cpu[0]:.0f} s", calib["load_serial"]),
        (f"calibration study, LocalCluster {args.workers} workers", f"{calib['tasks']} tasks",
         f"{calib['cluster_s']:.1f} s (start-up {calib['cluster_startup_s']:.1f} s)",
         f"{calib['speedup']:.2f}x ({calib['speedup_without_startup']:.2f}x without start-up);"
         f" task CPU {cpu[1]:.0f} s",
         calib["load_cluster"]),
    ]  # fmt: skip
    if smap:
        peak = max(smap["worker_peak_rss_mb"].values())
        rows.append((f"sensitivity map, LocalCluster {args.workers} workers",
                     f"{smap['points']} points / {smap['chunks']} chunks",
                     f"{smap['cluster_s']:.1f} s",
                     f"peak RSS per worker <= {peak:.0f} MB; task CPU {smap['task_cpu_s']:.0f} s",
                     smap["load"]))  # fmt: skip
        if "baseline" in smap:
            b = smap["baseline"]
            rows.append(("sensitivity map, unchunked in one process (baseline)",
                         f"{smap['points']} points", f"{b['seconds']:.1f} s",
                         f"peak RSS {b['peak_rss_mb']:.0f} MB ({b['peak_rss_mb'] / peak:.1f}x"
                         f" a worker); cluster speed-up {b['seconds'] / smap['cluster_s']:.2f}x",
                         b["load"]))  # fmt: skip
    payload = {"calibration": calib, "map": smap, "workers": args.workers}
    header = (
        "run",
        "size",
        "wall time",
        "speed-up / memory",
        "load avg (1, 5, 15 min) before, after",
    )
    write_report("studies", payload, rows, header)
    print(json.dumps({"identical_tables": calib["identical_tables"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
