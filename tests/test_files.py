"""Result CSVs: the fast row formatter writes what csv.writer writes, value for value."""
import csv
import io

import numpy as np

from hydraulic_vsc.files import csv_rows


def test_csv_rows_is_csv_writers_text():
    rng = np.random.default_rng(3)
    tables = [rng.normal(size=(200, 7)) * 10.0 ** rng.integers(-300, 300, size=(200, 7)),
              np.array([[0.0, -0.0, np.nan, np.inf, -np.inf, 1.0, 5e-324, 1.7976931348623157e308]]),
              np.zeros((3, 1)), np.zeros((0, 4))]
    for table in tables:
        reference = io.StringIO()
        csv.writer(reference).writerows(table.tolist())
        assert csv_rows(table) == reference.getvalue()
    back = np.array([[float(v) for v in line.split(",")] for line in csv_rows(tables[0]).splitlines()])
    assert np.array_equal(back, tables[0])   # every float reads back to itself
