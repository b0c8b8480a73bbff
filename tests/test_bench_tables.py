"""The thesis's tables: one real row measured, written as Markdown and CSV."""

import csv

import pytest

from sphnumba.bench_tables import COLUMNS, measure, write


@pytest.mark.slow
def test_a_thesis_row_is_measured_and_written(tmp_path):
    row = measure("thesis-01", "wcsph", "cpu", steps=2)
    # the thesis's scene 01: 4096 fluid and about 8030 solid particles
    assert row["n_fluid"] == 4096 and abs(row["n_solid"] - 8030) < 0.05 * 8030
    for k in ("ms_grid", "ms_neighbours", "ms_brute_neighbours", "ms_step", "fps_every_10",
              "fps_every_step", "fps_brute"):
        assert row[k] is not None and row[k] > 0, k
    # parts of a step cost less than the step; brute force costs more than the grid
    assert row["ms_grid"] < row["ms_step"]
    assert row["ms_brute_neighbours"] > row["ms_neighbours"]
    md, cs = write([row], tmp_path)
    assert md.read_text().count("\n") == 3
    back = next(csv.DictReader(cs.open()))
    assert list(back) == [c[0] for c in COLUMNS]
    assert float(back["ms_step"]) == pytest.approx(row["ms_step"])
