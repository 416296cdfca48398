"""Bad-input corpus (issue 10), measurement logs (CSV) and their checks against a robot.

Each case must raise LogFormatError (any other exception fails) naming the file, the line
or entry at fault and what is expected.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from bad_input_helpers import expect

import cdpr_pin
from cdpr_pin.exceptions import LogFormatError
from cdpr_pin.experiments.log_checks import check_log_for_robot
from cdpr_pin.experiments.logs import MeasurementLog, as_log, read_log

HEADER = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,dl_1,dl_2,dl_3,dl_4,roll,pitch"
ROWS = [
    "0.00,0,0.10,0.20,0.30,0.40,0,0,0,0,0.01,0.02",
    "0.01,0,0.11,0.21,0.31,0.41,0,0,0,0,0.01,0.02",
    "0.02,0,0.12,0.22,0.32,0.42,0,0,0,0,0.01,0.02",
    "1.00,1,0.13,0.23,0.33,0.43,0.05,0.05,0.05,0.05,0.01,0.02",
    "1.01,1,0.14,0.24,0.34,0.44,0.05,0.05,0.05,0.05,0.01,0.02",
]


def _cell(row: int, column: str, value: str):
    col = HEADER.split(",").index(column)

    def edit(header, rows):
        cells = rows[row].split(",")
        cells[col] = value
        rows[row] = ",".join(cells)
        return header, rows

    return edit


def _header(new):
    return lambda header, rows: (new, rows)


def _rows(new):
    return lambda header, rows: (header, new(rows))


def _scale(columns, factor):
    cols = [HEADER.split(",").index(c) for c in columns]

    def edit(header, rows):
        out = []
        for r in rows:
            cells = r.split(",")
            for c in cols:
                cells[c] = repr(float(cells[c]) * factor)
            out.append(",".join(cells))
        return header, out

    return edit


def _shift(column, value):
    """Add ``value`` to ``column`` in every row (e.g. a constant dl_i offset)."""
    col = HEADER.split(",").index(column)

    def edit(header, rows):
        out = []
        for r in rows:
            cells = r.split(",")
            cells[col] = repr(float(cells[col]) + value)
            out.append(",".join(cells))
        return header, out

    return edit


def _drop_column(name):
    def edit(header, rows):
        k = header.split(",").index(name)
        drop = lambda line: ",".join(v for i, v in enumerate(line.split(",")) if i != k)  # noqa: E731
        return drop(header), [drop(r) for r in rows]

    return edit


CSV_CASES = {  # line numbers: the header is line 1, data rows start at line 2
    "header_only": (_rows(lambda r: []), r"no data rows after the header \(line 1\)"),
    "empty_file": (lambda h, r: ("", []), r"no header line"),
    "missing_t": (_drop_column("t"), r"missing column 't'"),
    "missing_segment": (_drop_column("segment"), r"missing column 'segment'"),
    "no_swivel": (_header(HEADER.replace("sigma_", "s_")), r"needs sigma_1..sigma_n or dsigma"),
    "roll_without_pitch": (_drop_column("pitch"), r"both 'roll' and 'pitch'"),
    "numbering": (_header(HEADER.replace("sigma_3", "sigma_7")), r"sigma_i columns .* 1..n"),
    "duplicate_column": (_header(HEADER.replace("sigma_3", "sigma_2")), r"duplicated .*sigma_2"),
    "short_row": (
        _rows(lambda r: [*r[:2], r[2].rsplit(",", 1)[0], *r[3:]]),
        r":4: 11 values, the header has 12",
    ),
    "not_a_number": (_cell(1, "sigma_2", "abc"), r":3: column 'sigma_2': expected a number.*'abc'"),
    "nan_swivel": (_cell(2, "sigma_1", "nan"), r":4: column 'sigma_1'.*NaN not allowed"),
    "empty_swivel": (_cell(2, "sigma_1", ""), r":4: column 'sigma_1'.*NaN not allowed"),
    "inf_roll": (_cell(0, "roll", "inf"), r":2: column 'roll'"),
    "t_decreasing": (_cell(2, "t", "0.005"), r"line 4: t = 0\.005 s does not increase"),
    "t_repeated": (_cell(2, "t", "0.01"), r"line 4: t = 0\.01 s does not increase"),
    "segment_fraction": (_cell(4, "segment", "1.5"), r":6: 'segment' must hold integers"),
    "dl_varies": (_cell(4, "dl_2", "0.06"), r"line 5: dl_2 varies within segment 1 .*l_i"),
    "dl_in_segment_0": (
        _shift("dl_3", 0.01),
        r"line 2: dl_3 = 0\.01 m in the first segment.*must be 0 there",
    ),
    "sigma_1e300": (_cell(1, "sigma_4", "1e300"), r"line 3: sigma_4 = 1e\+300 .*radians"),
    "sigma_in_degrees": (
        _scale(["sigma_1", "sigma_2", "sigma_3", "sigma_4"], 180 / np.pi),
        r"line 2: sigma_\d = .*beyond \+-6\.283.*radians, not degrees",
    ),
    "roll_in_degrees": (
        _scale(["roll", "pitch"], 180 / np.pi * 100),
        r"line 2: roll = .*beyond \+-1\.571.*radians, not degrees",
    ),
    "dl_in_km": (_scale(["dl_1", "dl_2", "dl_3", "dl_4"], 1e5), r"line 5: dl_1 = 5000 .*metres"),
    "yaw_alone": (
        lambda h, r: (h.replace(",roll,pitch", ",yaw"), [x.rsplit(",", 1)[0] for x in r]),
        r"yaw needs the roll and pitch columns",
    ),
}


@pytest.mark.parametrize("case", sorted(CSV_CASES))
def test_bad_csv_log(tmp_path, case):
    header, rows = CSV_CASES[case][0](HEADER, list(ROWS))
    path = tmp_path / "log.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    expect(lambda: read_log(path), LogFormatError, re.escape(str(path)), CSV_CASES[case][1])


def test_the_valid_log_reads(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("\n".join(["# a comment", HEADER, *ROWS]) + "\n")
    log = read_log(path)
    assert log.n_samples == 5 and log.comments == ("a comment",)
    np.testing.assert_array_equal(log.line_numbers, [3, 4, 5, 6, 7])


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (b"t,segment,sigma_1\n0,0,0.1\xb0\n", r"not UTF-8 text \(byte 25\)"),
        (b"\xff\xfet\x00", r"not UTF-8"),
    ],
    ids=["latin1_degree_sign", "utf16"],
)
def test_log_not_utf8(tmp_path, content, pattern):
    path = tmp_path / "log.csv"
    path.write_bytes(content)
    expect(lambda: read_log(path), LogFormatError, re.escape(str(path)), pattern)


def test_unreadable_sidecar(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("\n".join([HEADER, *ROWS]) + "\n")
    (tmp_path / "log.meta.json").write_text("{")
    expect(lambda: read_log(path), LogFormatError, r"log\.meta\.json: unreadable log sidecar")
    (tmp_path / "log.meta.json").write_text(json.dumps({"format": "cdpr_pin.log/1",
                                                        "comments": "x"}))  # fmt: skip
    expect(lambda: read_log(path), LogFormatError, r"'comments' must be a list")


def test_missing_log_file(tmp_path):
    expect(lambda: read_log(tmp_path / "nope.csv"), LogFormatError, r"cannot read .*nope\.csv")
    expect(lambda: read_log(tmp_path), LogFormatError, r"cannot read")


# -- checks against the robot (before any solver) -------------------------------------------
@pytest.fixture(scope="module")
def robot():
    return cdpr_pin.thesis_robot()


def _log(tmp_path, header, rows):
    path = tmp_path / "log.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    return read_log(path)


def test_cable_count_mismatch_names_the_log_and_the_robot(tmp_path, robot):
    header = "t,segment,sigma_1,sigma_2,sigma_3"
    log = _log(tmp_path, header, ["0,0,0.1,0.2,0.3", "0.01,0,0.1,0.2,0.3"])
    expect(lambda: check_log_for_robot(log, robot), LogFormatError, r"log\.csv",
           r"3 cables \(sigma_1..sigma_3\) but robot 'thesis' has 4")  # fmt: skip


def test_lengths_in_millimetres(tmp_path, robot):
    header = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,l_1,l_2,l_3,l_4"
    rows = ["0,0,0.1,0.2,0.3,0.4,1845,1845,1845,1845"]
    expect(lambda: _log(tmp_path, header, rows), LogFormatError, r"l_1 = 1845 .*millimetres")
    rows = ["0,0,0.1,0.2,0.3,0.4,950,950,950,950"]  # a 1 m robot in mm: plausible in metres
    log = _log(tmp_path, header, rows)
    expect(lambda: check_log_for_robot(log, robot), LogFormatError, r"log\.csv",
           r"l_i up to 950 m for robot 'thesis'.*millimetres")  # fmt: skip


def test_length_changes_in_millimetres(tmp_path, robot):
    rows = [r.replace(",0.05,0.05,0.05,0.05,", ",50,50,50,50,") for r in ROWS]
    log = _log(tmp_path, HEADER, rows)
    expect(lambda: check_log_for_robot(log, robot), LogFormatError, r"dl_i up to 50 m.*millimetres")


def test_tensions_in_the_wrong_unit(tmp_path, robot):
    header = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,tau_1,tau_2,tau_3,tau_4"
    log = _log(tmp_path, header, ["0,0,0.1,0.2,0.3,0.4,30000,3000,3000,"])  # mN; one empty
    assert np.isnan(log.tensions[0, 3])
    expect(lambda: check_log_for_robot(log, robot), LogFormatError,
           r"tau_i up to 30000 N .*newtons")  # fmt: skip


def test_nonpositive_lengths(tmp_path):
    header = "t,segment,sigma_1,sigma_2,sigma_3,sigma_4,l_1,l_2,l_3,l_4"
    path = tmp_path / "log.csv"
    path.write_text(f"{header}\n0,0,0.1,0.2,0.3,0.4,1.8,0,1.8,1.8\n")
    expect(lambda: read_log(path), LogFormatError, r"line 2: l_2 <= 0")


# -- Python API of the logs -----------------------------------------------------------------
def test_not_a_log():
    expect(lambda: as_log([1, 2, 3]), LogFormatError,
           r"log: expected a MeasurementLog or the path of a CSV log, got list")  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"t": "abc", "segment": [0], "swivel": [[0.1]]}, r"t: expected numbers"),
        (
            {"t": [0.0, 0.1], "segment": [0], "swivel": [[0.1], [0.2]]},
            r"segment: 1 rows, "
            r"expected 2",
        ),
        ({"t": [0.0], "segment": [0], "swivel": [0.1]}, r"swivel: expected 2 dimensions"),
        ({"t": [0.0], "segment": [0]}, r"give exactly one swivel group"),
        (
            {"t": [0.0], "segment": [0], "swivel": [[0.1]], "roll_pitch": [[0.1]]},
            r"roll_pitch: 1 columns, expected 2",
        ),
        ({"t": [0.0], "segment": [0], "swivel": [[np.nan]]}, r"sample 0: sigma_1 is nan"),
        (
            {"t": [0.0], "segment": [0], "swivel": [[0.1]], "lengths": [[np.inf]]},
            r"sample 0: l_1 is inf",
        ),
    ],
    ids=["t_string", "rows", "1d_swivel", "no_swivel", "roll_only", "nan", "inf_length"],
)
def test_bad_log_objects(kwargs, pattern):
    expect(lambda: MeasurementLog(**kwargs), LogFormatError, pattern)
