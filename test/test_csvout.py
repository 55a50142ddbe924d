"""The replay CSV writer: byte for byte what the csv module writes from the cell rules."""

import csv
import io
import math
import string

import numpy as np
import pytest

from roll_predictor.bag import csvout

NAN, INF = math.nan, math.inf
INTEGER = {csvout.COLUMNS.index("warning_level"), csvout.COLUMNS.index("active")}


def _reference(rows):
    """Write ``rows`` as the writer did before: csv.writer over the cells.

    A cell is ``''`` (non-finite), ``str(int(v))`` (integer columns) or ``repr(float(v))``.
    """
    out = io.StringIO(newline="")
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(csvout.COLUMNS)
    for row in rows:
        writer.writerow(["" if not math.isfinite(v) else str(int(v)) if i in INTEGER
                         else repr(float(v)) for i, v in enumerate(row[:len(csvout.COLUMNS)])])
    return out.getvalue().encode("utf-8")


def _rows(n=10_000, seed=0):
    rng = np.random.default_rng(seed)
    special = [NAN, INF, -INF, -0.0, 0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-5,
               1.0001e-4, 1e16, 9999999999999998.0, 1e22, 1.7976931348623157e308, 0.1, 1 / 3,
               -123456789012345678.0, 1.0, 100.0, 3]
    ints = [0, 1, 2, 1.0, 2.0, -0.0, 2.7, -0.5, 1e20, np.float64(1.0), np.int64(2), True]
    rows = []
    for i in range(n):
        row = rng.normal(size=len(csvout.COLUMNS)) * 10.0 ** rng.integers(-320, 300)
        row = [float(v) for v in row]
        row[i % len(row)] = special[i % len(special)]
        row[(7 * i) % len(row)] = special[(3 * i) % len(special)]
        for k, j in enumerate(sorted(INTEGER)):
            row[j] = ints[(i + k) % len(ints)]
        if i % 5 == 0:
            row[1] = np.float64(row[1])  # numpy scalars as the node path may hand them
        rows.append(tuple(row))
    return rows


def test_write_rows_equals_csv_writer(tmp_path):
    rows = _rows()
    rows[17] = rows[17][:9] + (NAN,) + rows[17][10:]  # non-finite integer cells: empty
    rows[4500] = rows[4500][:12] + (INF,) + rows[4500][13:]
    rows[4501] = rows[4501][:5]  # short and long rows: as many cells as the row has columns
    rows[4502] = rows[4502] + (1.0, 2.0)
    path = csvout.write_rows(tmp_path / "x.csv", iter(rows))  # any iterable
    data = path.read_bytes()
    assert data == _reference(rows)
    assert data.count(b"\n") == len(rows) + 1 and b"\r" not in data


def test_cells_never_need_quoting(tmp_path):
    text = csvout.write_rows(tmp_path / "x.csv", _rows(2000, seed=1)).read_text()
    allowed = set(string.digits + ".e+-")
    for line in text.splitlines()[1:]:
        cells = line.split(",")
        assert len(cells) == len(csvout.COLUMNS)
        assert all(set(cell) <= allowed for cell in cells), line
    assert list(csv.reader(io.StringIO(text))) == [line.split(",") for line in
                                                   text.splitlines()]


def test_error_leaves_the_same_partial_file(tmp_path):
    rows = _rows(6000, seed=2)
    rows[5000] = (None,) + rows[5000][1:]
    with pytest.raises(TypeError):
        csvout.write_rows(tmp_path / "x.csv", rows)
    assert (tmp_path / "x.csv").read_bytes() == _reference(rows[:5000])


def test_no_rows_header_only(tmp_path):
    data = csvout.write_rows(tmp_path / "x.csv", []).read_bytes()
    assert data == _reference([]) == (",".join(csvout.COLUMNS) + "\n").encode()


def test_round_trip_of_replay_rows(tmp_path):
    rows = [r for r in _rows(3000, seed=3) if len(r) == len(csvout.COLUMNS)]
    back = csvout.read_rows(csvout.write_rows(tmp_path / "x.csv", rows))
    table = csvout.rows_table(rows)
    for i, name in enumerate(csvout.COLUMNS):
        expect = table[name] if i not in INTEGER else np.trunc(table[name])
        np.testing.assert_array_equal(back[name], expect, err_msg=name)
