"""Studies: spec validation and expansion, stable task ids, serial runs, failures recorded,
checkpoints and resume, tables, summaries and the ``cdpr study`` command."""

import json

import numpy as np
import pytest

from cdpr_pin.app.cli import main
from cdpr_pin.exceptions import ConfigurationError
from cdpr_pin.studies import (
    RUN_COLUMNS,
    load_spec,
    pending_tasks,
    read_points,
    read_table,
    run_study,
    spec_from_dict,
)
from cdpr_pin.studies.grids import grid_chunk
from cdpr_pin.studies.summary import calibration_summary, map_summary

# A reduced calibration config: one 60-sample swing (tasks take ~0.1 s).
TINY = {"name": "tiny", "centres": [[0.0, 0.0, -1.0, 0.0]], "samples_per_swing": 60}
OUTSIDE = {"name": "outside", "centres": [[0.0, 0.0, 3.0, 0.0]], "samples_per_swing": 60}


def tiny_spec(extra_variants=(), seeds=2):
    return spec_from_dict(
        {
            "name": "tiny",
            "kind": "calibration",
            "fixed": {"config": TINY},
            "axes": {
                "seed": {"range": [0, seeds]},
                "variant": [
                    {"method": "ml_inclinometer", "encoders": "absolute"},
                    {
                        "method": "absolute_swivel",
                        "encoders": "absolute",
                        "guess_scale": 1.05,
                        "max_iterations": 8,
                    },
                    *extra_variants,
                ],
            },
        }
    )


def without_timing(table):
    return table.drop(columns=[c for c in RUN_COLUMNS if c in table])


def test_shipped_calibration_study_is_the_docs_grid():
    spec = load_spec("calibration_study")
    tasks = spec.tasks()
    assert len(tasks) == 7 * 5 * 10
    labels = list(dict.fromkeys(t.params["label"] for t in tasks))
    assert labels == [
        "incremental_swivel", "absolute_swivel", "swivel_inclinometer", "ml_incremental",
        "ml_absolute", "ml_inclinometer", "ml_inclinometer_abs",
    ]  # fmt: skip
    thesis = [t for t in tasks if t.params["method"] == "absolute_swivel"]
    assert all(t.params["guess_scale"] == 1.1 and t.params["max_iterations"] == 30 for t in thesis)
    abs_incl = [t for t in tasks if t.params["label"] == "ml_inclinometer_abs"]
    assert {t.params["encoders"] for t in abs_incl} == {"absolute"}
    assert len({t.id for t in tasks}) == len(tasks)


def test_task_ids_are_stable_and_depend_on_every_parameter():
    a, b = tiny_spec().tasks(), tiny_spec().tasks()
    assert [t.id for t in a] == [t.id for t in b]
    assert a[0].id.startswith("tiny-ml_inclinometer-0-")
    other = spec_from_dict({**tiny_spec().to_dict(), "fixed": {"config": TINY, "noise_scale": 2.0}})
    assert not {t.id for t in a} & {t.id for t in other.tasks()}


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"kind": "nope"}, "kind must be one of"),
        ({"kind": "calibration", "axes": {"method": ["ml_absolute"]}, "extra": 1}, "unknown keys"),
        (
            {"kind": "calibration", "axes": {"method": ["nope"]}, "fixed": {"config": "A"}},
            "unknown calibration method",
        ),
        ({"kind": "calibration", "axes": {"method": ["ml_absolute"]}}, "no value for"),
        (
            {"kind": "calibration", "fixed": {"config": "A", "method": "ml_absolute", "lr": 1}},
            "unknown parameters",
        ),
        ({"kind": "calibration", "axes": {"seed": []}}, "non-empty list"),
        (
            {
                "kind": "calibration",
                "fixed": {"config": TINY, "method": "ml_absolute", "source": "synthetic"},
            },
            "synthetic logs exist",
        ),
        ({"kind": "sensitivity_map", "fixed": {"chunk": 0}}, "chunk must be"),
        ({"kind": "workspace", "fixed": {"shape": [2, 2]}}, "shape: expected 4 positive"),
        ({"kind": "workspace", "fixed": {"box": [[0, -1]] * 4}}, "low <= high"),
        ({"kind": "workspace", "fixed": {"robot": "nope"}}, "unknown embedded robot"),
        (
            {"kind": "workspace", "fixed": {"robot": {"pulleys": "p.yaml", "mass": 2}}},
            "robot: unknown keys",
        ),
    ],
)
def test_bad_specs_are_rejected_with_the_reason(bad, message):
    with pytest.raises(ConfigurationError, match=message):
        spec_from_dict(bad, source="bad.yaml")


def test_unknown_spec_name_lists_the_shipped_ones():
    with pytest.raises(ConfigurationError, match="calibration_study"):
        load_spec("no_such_study")


def test_grid_chunks_rebuild_the_workspace_grid():
    from cdpr_pin import embedded_robot
    from cdpr_pin.statics import workspace_grid

    shape = [5, 4, 3, 2]
    box = [[-0.5, 0.5], [-0.3, 0.3], [-1.2, -0.8], [-0.1, 0.1]]
    full = workspace_grid(embedded_robot("thesis"), np.array(box), shape)
    spec = spec_from_dict({"kind": "workspace", "fixed": {"shape": shape, "box": box, "chunk": 25}})
    tasks = spec.tasks()
    assert len(tasks) == 5 and tasks[-1].params["stop"] == 120
    parts = np.concatenate([grid_chunk(t.params) for t in tasks])
    np.testing.assert_array_equal(parts, full)


def test_serial_study_records_results_failures_and_resumes(tmp_path):
    failing = {"label": "outside", "method": "ml_absolute", "config": OUTSIDE}
    spec = tiny_spec([failing])
    result = run_study(spec, tmp_path, progress=False)
    table = result.table
    assert (result.n_tasks, result.n_run, result.n_failed) == (6, 6, 2)
    assert list(table["task_id"]) == [t.id for t in spec.tasks()]
    bad = table[table["label"] == "outside"]
    assert (bad["status"] == "error").all()
    assert bad["error"].str.contains("ConfigurationError: swing centre").all()
    good = table[table["status"] == "ok"]
    assert len(good) == 4 and good["l0_error_m_1"].notna().all()
    # errors are the estimates minus the truth, in m
    np.testing.assert_allclose(good["l0_error_m_2"], good["l0_m_2"] - good["l0_true_m_2"])
    assert (good["max_abs_error_m"] < 0.5).all() and (good["elapsed_s"] > 0).all()
    # the same spec again: every task comes from its checkpoint
    again = run_study(spec, tmp_path, progress=False)
    assert (again.n_run, again.n_reused) == (0, 6)
    assert without_timing(again.table).equals(without_timing(table))
    # one more seed: only the new tasks run
    bigger = tiny_spec([failing], seeds=3)
    todo, reused = pending_tasks(bigger, tmp_path)
    assert len(todo) == 3 and len(reused) == 6
    assert run_study(bigger, tmp_path, progress=False).n_run == 3
    # retry_failed reruns the failures only
    assert run_study(bigger, tmp_path, progress=False, retry_failed=True).n_run == 3


def test_same_seed_gives_the_same_log_for_every_method(tmp_path):
    table = run_study(tiny_spec(), tmp_path, progress=False).table
    for _, rows in table.groupby("seed"):
        assert rows["l0_true_m_1"].nunique() == 1
    assert table.groupby("label")["l0_m_1"].nunique().min() == 2  # seeds differ


def test_csv_table_reads_back(tmp_path):
    result = run_study(tiny_spec(), tmp_path, table_format="csv", progress=False)
    back = read_table(tmp_path)
    assert result.table_path.suffix == ".csv"
    np.testing.assert_allclose(back["l0_m_3"], result.table["l0_m_3"], rtol=1e-15)


def test_calibration_summary_groups_over_seeds(tmp_path):
    table = run_study(tiny_spec(seeds=3), tmp_path, progress=False).table
    text = calibration_summary(table, reference={("absolute_swivel", "tiny"): "thesis says"})
    lines = text.splitlines()
    assert lines[0].startswith("| method | config | seeds | conv | median max abs [mm]")
    assert len(lines) == 4 and lines[3].endswith("| thesis says |")
    rows = table[table["label"] == "ml_inclinometer"]
    expected = f"{np.median(1e3 * rows['max_abs_error_m']):.2f}"
    assert lines[2].split(" | ")[4] == expected


def test_map_study_matches_the_whole_map(tmp_path):
    import cdpr_pin
    from cdpr_pin.sensitivity import sensitivity_map
    from cdpr_pin.statics import static_workspace, workspace_grid

    shape = [6, 5, 4, 1]
    fixed = {"shape": shape, "chunk": 40, "measurement_bound": 0.02, "tilt_bound": 0.003}
    spec = spec_from_dict({"kind": "sensitivity_map", "fixed": fixed})
    result = run_study(spec, tmp_path, progress=False)
    assert result.n_tasks == 3 and result.ok
    robot = cdpr_pin.embedded_robot("thesis")
    ws = static_workspace(robot, workspace_grid(robot, shape=shape))
    smap = sensitivity_map(robot, ws, "lengths", measurement_bound=0.02, tilt_bound=0.003)
    points = read_points(tmp_path)
    assert len(points) == len(smap) == int(ws.feasible.sum())
    np.testing.assert_array_equal(points["grid_index"], np.flatnonzero(ws.feasible))
    np.testing.assert_allclose(points["position_error"], smap.position_error, rtol=1e-12)
    (totals,) = map_summary(result.table)
    assert totals["points"] == 120 and totals["feasible"] == len(smap)
    assert totals["position_error"][1] == pytest.approx(smap.ranges()["position_error"][1])


def test_robot_variants_and_config_files_relative_to_the_spec(tmp_path):
    import os

    from cdpr_pin.resources import robots_dir

    pulleys = os.path.relpath(robots_dir() / "offset" / "pulleys.yaml", tmp_path)
    spec = tmp_path / "variant.yaml"
    variant = {"pulleys": pulleys, "name": "offset-copy"}
    axes = {"robot": ["thesis", variant]}  # a mapping in a parameter's axis is its value
    spec.write_text(json.dumps({"kind": "workspace", "fixed": {"shape": [3, 3, 2, 1]},
                                "axes": axes}))  # fmt: skip
    result = run_study(load_spec(spec), tmp_path / "out", progress=False)
    assert result.ok and list(result.table["robot"]) == ["thesis", "offset-copy"]
    points = read_points(tmp_path / "out")
    assert len(points) == 36 and points["feasible"].any()
    (tmp_path / "plans").mkdir()
    (tmp_path / "plans" / "p.yaml").write_text(json.dumps(TINY))
    spec.write_text(json.dumps({"kind": "calibration", "fixed": {"method": "ml_absolute"},
                                "axes": {"config": ["B", "plans/p.yaml", TINY]}}))  # fmt: skip
    configs = [t.params["config"] for t in load_spec(spec).tasks()]
    assert configs == ["B", str(tmp_path / "plans" / "p.yaml"), TINY]


def test_cli_study_human_json_and_dry_run(tmp_path, capsys):
    spec = tmp_path / "tiny.yaml"
    spec.write_text(json.dumps(tiny_spec().to_dict()))  # JSON is YAML
    out = tmp_path / "out"
    assert main(["study", str(spec), "--out", str(out), "--dry-run"]) == 0
    assert "4 tasks, 0 checkpointed" in capsys.readouterr().out
    assert main(["study", str(spec), "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "4 tasks, 4 run now, 0 from checkpoints, 0 failed" in text
    assert (out / "results.parquet").is_file() and (out / "summary.md").is_file()
    assert (out / "figures" / "calibration_tiny.png").is_file()
    assert main(["study", str(spec), "--out", str(out), "--json", "--no-progress"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert (payload["tasks"], payload["run"], payload["reused"], payload["ok"]) == (4, 0, 4, True)


def test_cli_study_exit_code_and_errors(tmp_path, capsys):
    spec = tmp_path / "fails.yaml"
    spec.write_text(json.dumps(tiny_spec([{"method": "ml_absolute", "config": OUTSIDE}]).to_dict()))
    assert main(["study", str(spec), "--out", str(tmp_path / "o"), "--no-progress"]) == 1
    assert "failed outside-ml_absolute-0-" in capsys.readouterr().out
    assert main(["study", str(tmp_path / "missing.yaml"), "--out", str(tmp_path)]) == 2
    assert "no such file" in capsys.readouterr().err


def test_synthetic_source_runs_the_kinematic_swings(tmp_path):
    fixed = {"config": "P0", "source": "synthetic", "method": "ml_inclinometer",
             "encoders": "absolute"}  # fmt: skip
    spec = spec_from_dict({"kind": "calibration", "fixed": fixed})
    table = run_study(spec, tmp_path, progress=False).table
    assert table["status"].tolist() == ["ok"] and table["max_abs_error_m"].iloc[0] < 0.02
