"""The exact fast search of Jiang 2011 (§IV-D, footnotes 1–2) against brute force and known answers."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grasplib import rectangles as rect
from grasplib import search


def _same(fast, brute):
    """Identical rectangles, scores to 1e-9."""
    assert fast.shape == brute.shape
    np.testing.assert_array_equal(fast[:, :4], brute[:, :4])
    np.testing.assert_allclose(fast[:, 4], brute[:, 4], rtol=0, atol=1e-9)


def _check_contract(F, out, n_range, m_range, top, suppress):
    H, W = F.shape[1:]
    n_min, n_max = n_range
    m_min, m_max = (1, W) if m_range is None else m_range
    assert out.ndim == 2 and out.shape[1] == 5 and 1 <= len(out) <= top
    r, c, n, m, s = out.T
    assert np.all(np.diff(s) <= 0), "scores must be non-increasing"
    assert np.all((n >= n_min) & (n <= min(n_max, H)) & (m >= m_min) & (m <= min(m_max, W)))
    assert np.all((r >= 0) & (c >= 0) & (r + n <= H) & (c + m <= W))
    for row in out:  # the literal three-strip sum is the reported score
        assert search.score_rectangle(F, *row[:4].astype(int)) == pytest.approx(row[4], abs=1e-9)
    if suppress is not None:
        iou = search.box_iou(out[:, :4], out[:, :4])
        np.fill_diagonal(iou, 0)
        assert np.all(iou <= suppress + 1e-12)


def test_strip_bounds_known_values():
    expected = {1: (0, 1), 2: (0, 2), 3: (1, 2), 4: (1, 3), 5: (1, 4), 6: (2, 4), 7: (2, 5), 8: (2, 6), 9: (3, 6),
                10: (3, 7), 30: (10, 20)}
    for n, ab in expected.items():
        assert search.strip_bounds(n) == ab
    a, b = search.strip_bounds(np.arange(1, 200))
    n = np.arange(1, 200)
    assert np.array_equal(a, n - b)  # the two jaw strips have the same height
    assert np.all(b - a >= 1)  # the middle strip is never empty
    assert np.all(np.abs(a - n / 3) < 1) and np.all(np.abs((b - a) - n / 3) <= 2)
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="strip_bounds"):
            search.strip_bounds(bad)


@pytest.fixture(params=["scan", "per-width"])
def bounded_method(request, monkeypatch):
    """Run a test with each of the two exact methods for bounded jaw sizes (see ``search._best_gain``)."""
    monkeypatch.setattr(search, "_DIRECT_WIDTHS", 0 if request.param == "scan" else 10**9)
    return request.param


@contextlib.contextmanager
def _method(name):
    saved = search._DIRECT_WIDTHS
    search._DIRECT_WIDTHS = 0 if name == "scan" else 10**9
    try:
        yield
    finally:
        search._DIRECT_WIDTHS = saved


def test_fast_equals_brute_force_on_random_maps(bounded_method):
    rng = np.random.default_rng(20110509)
    cases = 0
    for trial in range(400):
        H, W = (int(v) for v in rng.integers(1, 10, 2))
        kind = trial % 4
        F = rng.standard_normal((3, H, W))
        if kind == 1:
            F -= 10.0  # all negative
        elif kind == 2:
            F = np.abs(F) + 0.01  # all positive
        n_min = int(rng.integers(1, H + 1))
        n_max = n_min if trial % 5 == 0 else int(rng.integers(n_min, H + 3))  # width 1, and beyond the map
        if trial % 3 == 0:
            m_range = None
        else:
            m_min = int(rng.integers(1, W + 1))
            m_range = (m_min, m_min if trial % 7 == 0 else int(rng.integers(m_min, W + 3)))
        suppress = (None, 0.5, 0.0, 0.3, 0.9)[trial % 5]
        top = int(rng.integers(1, 30))
        fast = search.max_sum_rectangles(F, (n_min, n_max), m_range, top=top, suppress=suppress)
        brute = search.brute_force(F, (n_min, n_max), m_range, top=top, suppress=suppress)
        _same(fast, brute)
        _check_contract(F, fast, (n_min, n_max), m_range, top, suppress)
        if kind == 1:
            assert fast[0, 4] < 0
        cases += 1
    assert cases == 400


def test_larger_maps_and_many_heights(bounded_method):
    rng = np.random.default_rng(7)
    for H, W, n_range, m_range in ((40, 33, (3, 25), None), (31, 45, (1, 31), (4, 12)), (20, 64, (5, 9), (1, 70))):
        F = rng.standard_normal((3, H, W))
        for suppress in (None, 0.5):
            _same(search.max_sum_rectangles(F, n_range, m_range, top=60, suppress=suppress),
                  search.brute_force(F, n_range, m_range, top=60, suppress=suppress))


def test_single_row_and_single_column_maps():
    rng = np.random.default_rng(3)
    row = rng.standard_normal((3, 1, 12))
    out = search.max_sum_rectangles(row, (1, 1), top=5, suppress=None)
    # one row: only the middle strip (F2) counts; the best is the maximum-sum subarray of F2's row
    f2 = row[1, 0]
    best = max(f2[i:j].sum() for i in range(12) for j in range(i + 1, 13))
    assert out[0, 4] == pytest.approx(best, abs=1e-12) and len(out) == 1
    col = rng.standard_normal((3, 12, 1))
    out = search.max_sum_rectangles(col, (1, 12), top=100, suppress=None)
    assert len(out) == sum(12 - n + 1 for n in range(1, 13))  # one candidate per row range
    assert np.all(out[:, 3] == 1)
    _same(out, search.brute_force(col, (1, 12), top=100, suppress=None))


def test_all_negative_map_returns_the_least_negative_rectangle():
    rng = np.random.default_rng(11)
    F = -rng.uniform(0.5, 2.0, (3, 15, 17))
    out = search.max_sum_rectangles(F, (1, 10), top=3)
    # a one-row rectangle is all middle strip: the best is the single least negative F2 pixel
    i, j = np.unravel_index(np.argmax(F[1]), F[1].shape)
    np.testing.assert_allclose(out[0], [i, j, 1, 1, F[1, i, j]])
    out = search.max_sum_rectangles(F, (4, 10), (3, None), top=3)
    assert out[0, 4] < 0 and out[0, 2] == 4 and out[0, 3] == 3  # the smallest allowed rectangle


def test_all_positive_map_takes_everything_allowed():
    rng = np.random.default_rng(12)
    F = rng.uniform(0.1, 1.0, (3, 14, 19))
    out = search.max_sum_rectangles(F, (1, 14), top=1)
    np.testing.assert_allclose(out[0, :4], [0, 0, 14, 19])
    assert out[0, 4] == pytest.approx(search.score_rectangle(F, 0, 0, 14, 19))
    out = search.max_sum_rectangles(F, (1, 14), (2, 6), top=1)
    assert out[0, 2] == 14 and out[0, 3] == 6


def test_planted_three_strip_pattern_is_found_exactly():
    rng = np.random.default_rng(5)
    H, W, (r0, c0, n0, m0) = 48, 60, (17, 23, 12, 7)
    a, b = search.strip_bounds(n0)
    F = -1.0 + 0.05 * rng.standard_normal((3, H, W))
    cols = slice(c0, c0 + m0)
    F[0, r0:r0 + a, cols] += 2.0  # top jaw strip likes F1
    F[1, r0 + a:r0 + b, cols] += 2.0  # middle strip likes F2
    F[2, r0 + b:r0 + n0, cols] += 2.0  # bottom jaw strip likes F3
    # the same bright region seen as the wrong strip scores badly: F2 elsewhere is -1
    out = search.max_sum_rectangles(F, (3, 25), top=10)
    np.testing.assert_array_equal(out[0, :4], [r0, c0, n0, m0])
    assert out[0, 4] == pytest.approx(search.score_rectangle(F, r0, c0, n0, m0))
    assert out[0, 4] > out[1, 4]
    np.testing.assert_array_equal(search.brute_force(F, (3, 25), top=1)[0, :4], [r0, c0, n0, m0])


def test_suppression_rule_and_plain_top_list():
    rng = np.random.default_rng(9)
    F = rng.standard_normal((3, 30, 30)) + 0.2
    plain = search.max_sum_rectangles(F, (3, 12), top=10_000, suppress=None)
    assert len(plain) == sum(30 - n + 1 for n in range(3, 13))  # every row range, once
    assert len({(int(r), int(n)) for r, _, n, _, _ in plain}) == len(plain)
    kept = search.max_sum_rectangles(F, (3, 12), top=25, suppress=0.5)
    # greedy: each kept rectangle is the best remaining one not clashing with those kept before it
    rows = [tuple(x) for x in plain]
    chosen = []
    for x in rows:
        if all(search.box_iou(np.array(x[:4]), np.array(k[:4]))[0, 0] <= 0.5 for k in chosen):
            chosen.append(x)
        if len(chosen) == 25:
            break
    np.testing.assert_allclose(kept, np.array(chosen))
    assert kept[0, 4] == plain[0, 4]


def test_min_score_cuts_the_result_exactly(bounded_method):
    rng = np.random.default_rng(21)
    F = rng.standard_normal((3, 25, 28))
    for m_range, suppress in ((None, 0.5), ((3, 9), 0.3), (None, None)):
        full = search.max_sum_rectangles(F, (2, 12), m_range, top=40, suppress=suppress)
        floor = (full[17, 4] + full[18, 4]) / 2  # between two scores: no rounding at the cut
        cut = search.max_sum_rectangles(F, (2, 12), m_range, top=40, suppress=suppress, min_score=floor)
        np.testing.assert_array_equal(cut, full[full[:, 4] >= floor])
        _same(cut, search.brute_force(F, (2, 12), m_range, top=40, suppress=suppress, min_score=floor))
    assert search.max_sum_rectangles(F, (2, 12), min_score=1e9).shape == (0, 5)


def test_box_iou_matches_polygon_iou():
    rng = np.random.default_rng(4)
    boxes = np.column_stack([rng.integers(0, 20, 30), rng.integers(0, 20, 30),
                             rng.integers(1, 12, 30), rng.integers(1, 12, 30)]).astype(float)

    def corners(bx):  # pixel (row i, col j) covers [j-0.5, j+0.5] x [i-0.5, i+0.5]
        r, c, n, m = bx.T
        x0, x1, y0, y1 = c - 0.5, c + m - 0.5, r - 0.5, r + n - 0.5
        return np.stack([np.column_stack([x0, y0]), np.column_stack([x1, y0]), np.column_stack([x1, y1]),
                         np.column_stack([x0, y1])], axis=1)

    np.testing.assert_allclose(search.box_iou(boxes, boxes), rect.iou(corners(boxes), corners(boxes)), atol=1e-12)


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_integer_maps_with_ties_match_brute_force_exactly(data):
    # small integers: sums are exact in float64 and ties are everywhere, so this pins the tie rule too
    H = data.draw(st.integers(1, 7), label="H")
    W = data.draw(st.integers(1, 7), label="W")
    values = data.draw(st.lists(st.integers(-3, 3), min_size=3 * H * W, max_size=3 * H * W), label="F")
    F = np.array(values, dtype=float).reshape(3, H, W)
    n_min = data.draw(st.integers(1, H), label="n_min")
    n_max = data.draw(st.integers(n_min, H + 2), label="n_max")
    m_range = data.draw(st.one_of(st.none(), st.tuples(st.integers(1, W), st.integers(1, W + 2))
                                  .map(lambda t: (t[0], max(t)))), label="m_range")
    suppress = data.draw(st.sampled_from([None, 0.0, 0.5, 0.75]), label="suppress")
    top = data.draw(st.integers(1, 20), label="top")
    with _method(data.draw(st.sampled_from(["scan", "per-width"]), label="bounded method")):
        fast = search.max_sum_rectangles(F, (n_min, n_max), m_range, top=top, suppress=suppress)
    brute = search.brute_force(F, (n_min, n_max), m_range, top=top, suppress=suppress)
    _same(fast, brute)
    _check_contract(F, fast, (n_min, n_max), m_range, top, suppress)


def test_input_types():
    rng = np.random.default_rng(1)
    F = rng.standard_normal((3, 9, 8))
    ref = search.max_sum_rectangles(F, (2, 6))
    _same(search.max_sum_rectangles(F.astype(np.float32).astype(np.float64), (2, 6)),
          search.brute_force(F.astype(np.float32), (2, 6)))
    Fi = np.round(F * 10).astype(np.int32)
    _same(search.max_sum_rectangles(Fi, (2, 6)), search.brute_force(Fi.astype(float), (2, 6)))
    assert ref.dtype == np.float64


@pytest.mark.parametrize("F, kwargs, match", [
    (np.zeros((2, 5, 5)), {}, r"shape \(2, 5, 5\)"),
    (np.zeros((3, 5)), {}, r"\(3, H, W\)"),
    (np.zeros((3, 0, 5)), {}, r"\(3, H, W\)"),
    (np.zeros((3, 5, 5), dtype=complex), {}, "real-valued"),
    (np.where(np.eye(5, dtype=bool)[None].repeat(3, 0), np.nan, 0.0), {}, r"non-finite.*F\[0, 0, 0\]"),
    (np.full((3, 5, 5), np.inf), {}, "non-finite"),
    (np.zeros((3, 5, 5)), {"n_range": (6, 8)}, "exceeds the map's 5 rows"),
    (np.zeros((3, 5, 5)), {"n_range": (0, 3)}, "1 <= min <= max"),
    (np.zeros((3, 5, 5)), {"n_range": (4, 2)}, "1 <= min <= max"),
    (np.zeros((3, 5, 5)), {"n_range": None}, "n_range"),
    (np.zeros((3, 5, 5)), {"n_range": (1, 2), "m_range": (6, 9)}, "exceeds the map's 5 columns"),
    (np.zeros((3, 5, 5)), {"n_range": ("a", 2)}, "pair"),
    (np.zeros((3, 5, 5)), {"n_range": (1, 2), "top": 0}, "top"),
    (np.zeros((3, 5, 5)), {"n_range": (1, 2), "suppress": 1.5}, "suppress"),
    (np.zeros((3, 5, 5)), {"n_range": (1, 2), "min_score": np.nan}, "min_score"),
])
def test_validation(F, kwargs, match):
    kwargs = {"n_range": (1, 3), **kwargs}
    for fn in (search.max_sum_rectangles, search.brute_force):
        with pytest.raises(ValueError, match=match):
            fn(F, **kwargs)


def test_scaling_table_reports_agreement():
    table = search.scaling_table(sizes=(8, 16), n_range=(2, 6), repeats=1)
    assert table["sizes"] == [8, 16] and table["agree"] == [True, True]
    assert all(t > 0 for t in table["fast_ms"]) and all(t > 0 for t in table["brute_ms"])
    assert sorted(table) == sorted(["sizes", "fast_ms", "brute_ms", "brute_repeats", "ratio", "agree", "n_range",
                                    "m_range", "top", "suppress", "repeats", "seed"])


def test_scaling_table_skips_brute_force_beyond_its_budget():
    table = search.scaling_table(sizes=(8, 16, 24), n_range=(2, 6), repeats=1, brute_budget_s=0.0)
    assert table["brute_ms"][0] > 0 and table["brute_ms"][1:] == [None, None]  # measured once, then predicted
    assert table["ratio"][1:] == [None, None] and table["agree"] == [True, None, None]
    assert table["brute_repeats"] == [1, 0, 0] and all(t > 0 for t in table["fast_ms"])
