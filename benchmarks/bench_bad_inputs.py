"""Time to failure of the CLI on garbage inputs (issue 10, target: well under 5 s), against
the start-up of a trivial command (``cdpr ik``) measured in the same run (fastest of 3 runs
each, wall time of the whole process), and the outcome count of the bad-input corpus
(``tests/test_bad_inputs_*.py``).

Run: ``python benchmarks/bench_bad_inputs.py`` (writes results/bad_inputs.{json,md}).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from common import write_report

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
REPEAT = 3  # runs per input (minimum reported)
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def cdpr(*argv, timeout=300.0) -> tuple[float, int, str]:
    """Wall time [s], exit status and last stderr line of ``cdpr argv``."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "cdpr_pin.app.cli", *argv], env=ENV,
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip
    lines = proc.stderr.strip().splitlines()
    return time.perf_counter() - t0, proc.returncode, lines[-1] if lines else ""


def garbage(folder: Path) -> dict[str, list[str]]:
    """Bad inputs: a simulated log in degrees, a real log in millimetres, a log of another
    robot, an oversized grid, an output path into a missing folder."""
    assert cdpr("simulate", "C", "--out", str(folder / "C"), "--quiet")[1] == 0
    lines = (folder / "C" / "log.csv").read_text().splitlines()
    header = lines[0].split(",")
    angles = [i for i, h in enumerate(header) if h.startswith("dsigma") or h in ("roll", "pitch")]
    degrees = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        for i in angles:
            cells[i] = repr(float(cells[i]) * 57.29577951308232)
        degrees.append(",".join(cells))
    (folder / "degrees.csv").write_text("\n".join(degrees) + "\n")
    real = [ln for ln in (DATA / "freemotion02_head.csv").read_text().splitlines()
            if not ln.startswith("#")]  # fmt: skip
    cols = [i for i, h in enumerate(real[0].split(",")) if h.startswith("l_")]
    mm = [real[0]] + [",".join(repr(float(c) * 1000) if i in cols else c
                               for i, c in enumerate(r.split(","))) for r in real[1:]]  # fmt: skip
    (folder / "mm.csv").write_text("\n".join(mm) + "\n")
    keep = [i for i, h in enumerate(header) if not h.endswith("_4")]
    (folder / "three.csv").write_text(
        "\n".join(",".join(line.split(",")[i] for i in keep) for line in lines) + "\n"
    )
    irma = str(DATA / "irma4u_robot.json")
    return {
        "calibrate: log in degrees (config C)": ["calibrate", str(folder / "degrees.csv")],
        "calibrate: real log in millimetres": [
            "calibrate",
            str(folder / "mm.csv"),
            "--robot-json",
            irma,
        ],
        "calibrate: log of a 3-cable robot": ["calibrate", str(folder / "three.csv")],
        "dk: log in degrees": ["dk", str(folder / "degrees.csv")],
        "sensitivity --grid 400 400 400 1": [
            "sensitivity",
            "--grid",
            "400",
            "400",
            "400",
            "1",
            "--out",
            str(folder / "s"),
        ],
        "workspace --out into a missing folder": [
            "workspace",
            "--out",
            str(folder / "no" / "ws.csv"),
        ],
        "demo --out a foreign folder": ["demo", "--out", str(DATA)],
    }


def corpus_outcomes() -> dict:
    """pytest outcome counts of the corpus files (junit XML)."""
    with tempfile.TemporaryDirectory() as tmp:
        xml = Path(tmp) / "corpus.xml"
        files = sorted(str(p) for p in (ROOT / "tests").glob("test_bad_inputs_*.py"))
        subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        f"--junitxml={xml}", *files], env=ENV, cwd=ROOT,
                       capture_output=True, check=False)  # fmt: skip
        counts = {"rejected with a clear CdprError": 0, "xfail (other owners' code)": 0,
                  "failed": 0}  # fmt: skip
        per_file: dict[str, int] = {}
        for case in ET.parse(xml).getroot().iter("testcase"):
            name = case.get("classname", "").rsplit(".", 1)[-1]
            per_file[name] = per_file.get(name, 0) + 1
            if case.find("skipped") is not None:
                counts["xfail (other owners' code)"] += 1
            elif case.find("failure") is not None or case.find("error") is not None:
                counts["failed"] += 1
            else:
                counts["rejected with a clear CdprError"] += 1
        return {"outcomes": counts, "cases_per_file": per_file}


def main() -> None:
    baseline = min(cdpr("ik", "--quiet")[0] for _ in range(REPEAT))
    rows, results = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, argv in garbage(Path(tmp)).items():
            runs = [cdpr(*argv) for _ in range(REPEAT)]  # a shared machine: keep the fastest
            seconds, status, message = min(runs)
            results[label] = {"elapsed_s": seconds, "runs_s": [r[0] for r in runs],
                              "exit_status": status, "message": message}  # fmt: skip
            rows.append((label, f"{seconds:.2f}", f"{seconds / baseline:.2f}", status,
                         message[:110].replace("|", "/")))  # fmt: skip
    corpus = corpus_outcomes()
    for outcome, count in corpus["outcomes"].items():
        rows.append((f"corpus: {outcome}", "", "", "", count))
    write_report(
        "bad_inputs",
        {"baseline_cdpr_ik_s": baseline, "garbage": results, "corpus": corpus},
        rows,
        ("input", "time to failure [s]", "ratio to `cdpr ik`", "exit", "message"),
    )


if __name__ == "__main__":
    main()
