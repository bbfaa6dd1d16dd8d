"""The published numbers in grasplib.papers: pinned against the paper texts, and each table's own totals."""

from __future__ import annotations

import numpy as np
import pytest

from grasplib import detectors, papers


def test_jiang2011_table2_totals_as_printed():
    # Jiang 2011 Table II, "Total" row: prediction 91.6, reaching 92.1, hold 87.9
    assert papers.JIANG2011_TABLE2["Total"] == (91.6, 92.1, 87.9)
    assert papers.JIANG2011_TABLE2["Total"].holding == 87.9
    objects = [v for k, v in papers.JIANG2011_TABLE2.items() if k != "Total"]
    assert len(objects) == 12
    # the total is the mean over the 12 objects, to the paper's rounding
    np.testing.assert_allclose(np.mean(objects, axis=0), papers.JIANG2011_TABLE2["Total"], atol=0.05)


def test_jiang2011_table1_average_row_matches_its_rows_and_the_summary():
    rows = {k: v for k, v in papers.JIANG2011_TABLE1.items() if k != "Average"}
    assert len(rows) == 9  # 9 test categories (§VII-A)
    assert all(len(v) == len(papers.JIANG2011_TABLE1_COLUMNS) for v in papers.JIANG2011_TABLE1.values())
    average = papers.JIANG2011_TABLE1["Average"]
    np.testing.assert_allclose(np.mean(list(rows.values()), axis=0), average, atol=0.05)
    # the prose of §VII-A: 74.7 → 85.5 → 95.4 % (object-specific, rectangle metric)
    assert [c.rectangle for c in average[:3]] == [74.7, 85.5, 95.4]
    for (method, training), cell in zip(papers.JIANG2011_TABLE1_COLUMNS, average, strict=True):
        key = method if training == "object-specific" else f"{method} ({training})"
        summary = papers.JIANG2011_TABLE1_AVERAGE[key]
        assert (summary["point"], summary["rectangle"], summary["training"]) == (cell.point, cell.rectangle, training)
        assert papers.jiang2011_table1(method, training)["Average"] == cell


def test_jiang2011_columns_name_registered_detectors():
    names = set(detectors.names())
    assert {m for m, _ in papers.JIANG2011_TABLE1_COLUMNS} <= names
    with pytest.raises(KeyError, match="no column"):
        papers.jiang2011_table1("jiang2011-one-step-rgb", "general")


def test_zhang2019_tables_as_printed():
    t1 = papers.ZHANG2019_TABLE1
    assert len(t1) == 13 and all(t.attempts == 15 for t in t1)
    assert [t.objects for t in t1 if t.scene == "multiple objects"] == ["5 objects", "8 objects", "8 objects"]
    assert all(0 <= t.no_rf <= t.with_rf <= 100 for t in t1)
    assert papers.ZHANG2019_TABLE1_AVERAGE == {"no_rf": 79.12, "with_rf": 93.1}
    t2 = papers.ZHANG2019_TABLE2
    assert t2["Ours"] == (94.26, 28)
    assert t2["ZF-net [14]"] == (93.2, None)  # speed printed as "_"
    assert len(t2) == 6


def test_le2010_tables_as_printed():
    assert papers.LE2010_TABLE1["optimize NDCG"]["ndcg10"] == 88.52
    assert papers.LE2010_TABLE2["our method"] == papers.LE2010_TABLE1["optimize NDCG"]  # the same model
    t3 = np.array(list(papers.LE2010_TABLE3.values()), dtype=float)
    assert t3.shape == (8, 2)
    for j, who in enumerate(("previous method", "our method")):
        mean, std = papers.LE2010_TABLE3_MEAN_STD[who]
        assert t3[:, j].mean() == pytest.approx(mean, abs=0.01)
        assert t3[:, j].std(ddof=1) == pytest.approx(std, abs=0.01)


def test_saxena2008_tables_as_printed():
    t1 = papers.SAXENA2008_TABLE1
    assert len(t1) == 13  # 13 novel object classes
    medium = np.array([(p, g) for size, p, g in t1.values() if size == "medium"], dtype=float)
    m = papers.SAXENA2008_TABLE1_AVERAGE["medium"]
    np.testing.assert_allclose(medium.mean(axis=0), (m["prediction"], m["grasp_success"]))
    assert papers.SAXENA2008_TABLE1_AVERAGE["all"] == {"prediction": 81.3, "grasp_success": 76}
    assert {g for _, g in papers.SAXENA2008_TABLE2.values()} == {papers.SAXENA2008_CLUTTER_SUCCESS}
    assert papers.SAXENA2008_TABLE3["plate"] == (100, 85)


def test_every_number_is_a_percentage():
    def cells(x):
        if isinstance(x, dict):
            for v in x.values():
                yield from cells(v)
        elif isinstance(x, tuple):
            for v in x:
                yield from cells(v)
        elif isinstance(x, int | float) and not isinstance(x, bool):
            yield x

    tables = [papers.JIANG2011_TABLE1, papers.JIANG2011_TABLE2, papers.LE2010_TABLE1, papers.LE2010_TABLE2,
              papers.LE2010_TABLE3, papers.SAXENA2008_TABLE1, papers.SAXENA2008_TABLE2, papers.SAXENA2008_TABLE3,
              papers.JIANG2011_LATER_WORK_CORNELL, papers.ZHANG2019_TABLE1_AVERAGE]
    for table in tables:
        assert all(0 <= v <= 100 for v in cells(table))
