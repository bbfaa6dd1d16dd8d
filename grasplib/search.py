"""Jiang 2011's exact fast search (§IV-D, §IV-E, footnotes 1 and 2): the best three-strip rectangles of one orientation.

The first step of Jiang's cascade scores a rectangle ``G`` (rows ``r .. r+n-1``, columns ``c .. c+m-1`` of the image
rotated for one orientation, the Jiang form of :mod:`grasplib.rectangles`) by a linear model on features that are
sums over pixels (Eq. 3). With the three horizontal strips of §IV-E the score becomes (Fig. 4)

    f(G) = Σ_{top strip} F1 + Σ_{middle strip} F2 + Σ_{bottom strip} F3,

where ``F1, F2, F3`` are per-pixel score maps the caller computes from the model's weights. Finding the best ``G`` is
the maximum-sum submatrix problem. For each row range ``(r, n)`` the score of column ``y`` is a difference of
cumulative sums (footnote 2: F1 over the top third of the rows, F2 over the middle, F3 over the bottom), and the best
column range is one Kadane scan over the columns (footnote 1). Here both run on all row ranges of one height at once
with numpy, and Kadane's scan is written in its prefix-sum form ``max_j P[j] − min_{i<j} P[i]``, which also handles
the jaw-size limits ``m_min ≤ j − i ≤ m_max`` exactly with a sliding-window minimum.

The strips are defined once, by :func:`strip_bounds`; the feature code imports it so that features and search agree.
:func:`brute_force` is the exhaustive reference with the identical contract, for the tests and the benchmark.
"""

from __future__ import annotations

import time

import numpy as np

DEFAULT_SUPPRESS = 0.5  # greedy suppression: drop a candidate whose IoU with a kept one exceeds this


def strip_bounds(n):
    """The three horizontal strips of an ``n``-row rectangle (Jiang 2011, §IV-E, Fig. 3): ``(a, b)``.

    Rows ``[0, a)`` are the top jaw strip, ``[a, b)`` the middle strip and ``[b, n)`` the bottom jaw strip, with
    ``a = n // 3`` and ``b = n - n // 3``: the two jaw strips have the same height ``⌊n/3⌋`` and the middle strip
    takes the remainder (``⌊n/3⌋``, ``⌊n/3⌋ + 1`` or ``⌊n/3⌋ + 2`` rows). The middle strip is never empty, so the
    ratios ``φT/φM`` of §IV-F never divide by an empty strip; for ``n < 3`` the jaw strips are empty.

    Parameters
    ----------
    n : int or integer ndarray
        Rectangle height(s) in rows (the opening width, in pixels of the rotated image), ``n ≥ 1``.

    Returns
    -------
    a, b : int or integer ndarray (same shape as ``n``)
        ``0 ≤ a ≤ b ≤ n`` with ``a == n - b``.
    """
    arr = np.asarray(n)
    if not np.issubdtype(arr.dtype, np.integer):
        if not (np.issubdtype(arr.dtype, np.floating) and np.all(arr == np.round(arr))):
            raise ValueError(f"strip_bounds needs integer rectangle heights, got {n!r}")
        arr = arr.astype(np.int64)
    if np.any(arr < 1):
        raise ValueError(f"strip_bounds needs rectangle heights n >= 1, got {n!r}")
    t = arr // 3
    if arr.ndim == 0:
        return int(t), int(arr - t)
    return t, arr - t


def score_rectangle(F: np.ndarray, r: int, c: int, n: int, m: int) -> float:
    """The three-strip score of one rectangle by literal summation (Jiang 2011, §IV-E, Fig. 4).

    Parameters
    ----------
    F : float ndarray ``(3, H, W)``
        Per-pixel scores ``F1, F2, F3`` (a pixel's score when it lies in the top / middle / bottom strip).
    r, c, n, m : int
        Upper-left pixel (row, column) and size (rows, columns); the rectangle must lie inside the map.

    Returns
    -------
    float
        ``Σ F1[top] + Σ F2[middle] + Σ F3[bottom]``, strips from :func:`strip_bounds`.
    """
    F = np.asarray(F, dtype=float)
    r, c, n, m = int(r), int(c), int(n), int(m)
    if F.ndim != 3 or F.shape[0] != 3:
        raise ValueError(f"F must have shape (3, H, W), got {F.shape}")
    if n < 1 or m < 1 or r < 0 or c < 0 or r + n > F.shape[1] or c + m > F.shape[2]:
        raise ValueError(f"rectangle r={r} c={c} n={n} m={m} does not lie in a map of shape {F.shape[1:]}")
    a, b = strip_bounds(n)
    cols = slice(c, c + m)
    return float(F[0, r:r + a, cols].sum() + F[1, r + a:r + b, cols].sum() + F[2, r + b:r + n, cols].sum())


def _validate(F, n_range, m_range, top, suppress, min_score=None):
    F = np.asarray(F)
    if F.ndim != 3 or F.shape[0] != 3 or F.shape[1] < 1 or F.shape[2] < 1:
        raise ValueError(f"F must be a (3, H, W) stack of the score maps F1, F2, F3, got shape {F.shape}")
    if not (np.issubdtype(F.dtype, np.floating) or np.issubdtype(F.dtype, np.integer)):
        raise ValueError(f"F must be a real-valued array, got dtype {F.dtype}")
    F = F.astype(np.float64, copy=False)
    bad = ~np.isfinite(F)
    if bad.any():
        k, i, j = np.argwhere(bad)[0]
        raise ValueError(f"F has {int(bad.sum())} non-finite value(s) (NaN or inf), the first at "
                         f"F[{k}, {i}, {j}] = {F[k, i, j]}; fill missing scores before searching")
    H, W = F.shape[1:]

    def bounds(rng, name, extent, axis):
        if rng is None:
            return 1, extent
        try:
            lo, hi = (int(v) if v is not None else None for v in rng)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{name} must be a pair (min, max) of integers, got {rng!r}") from e
        lo = 1 if lo is None else lo
        hi = extent if hi is None else hi
        if lo < 1 or hi < lo:
            raise ValueError(f"{name} = {rng!r} must satisfy 1 <= min <= max")
        if lo > extent:
            raise ValueError(f"{name} = {rng!r}: the smallest size {lo} exceeds the map's {extent} {axis}, so no "
                             f"rectangle fits")
        return lo, min(hi, extent)  # sizes beyond the map do not exist: clipping removes no rectangle

    if n_range is None:
        raise ValueError("n_range (the gripper's opening-width limits in rows) is required")
    n_min, n_max = bounds(n_range, "n_range", H, "rows")
    m_min, m_max = bounds(m_range, "m_range", W, "columns")
    if isinstance(top, bool) or not isinstance(top, int | np.integer) or top < 1:
        raise ValueError(f"top must be a positive integer, got {top!r}")
    if suppress is not None and not (0.0 <= float(suppress) <= 1.0):
        raise ValueError(f"suppress must be None or an IoU threshold in [0, 1], got {suppress!r}")
    if min_score is not None and not np.isfinite(float(min_score)):
        raise ValueError(f"min_score must be None or a finite number, got {min_score!r}")
    return F, (n_min, n_max), (m_min, m_max)


def _trailing_min(P: np.ndarray, length: int) -> np.ndarray:
    """``Q[k] = min P[max(0, k − length + 1) .. k]`` along axis 0 of ``P`` ``(K, R)``, by doubling.

    ``⌈log2 length⌉`` vectorised passes (a sparse-table / Hillis–Steele scan); ``length ≥ K`` is the prefix minimum.
    Exact: every output is one of the inputs. Used on small blocks (the candidates' rows).
    """
    length = min(length, len(P))
    A, B = P.copy(), np.empty_like(P)
    s = 1
    while 2 * s <= length:  # ping-pong buffers: after this step A[k] = min over the trailing window of length 2s
        np.minimum(A[s:], A[:-s], out=B[s:])
        B[:s] = A[:s]
        A, B = B, A
        s *= 2
    d = length - s
    if d > 0:
        np.minimum(A[d:], A[:-d], out=B[d:])
        B[:d] = A[:d]
        A = B
    return A


def _integral(F):
    """The four ``(H+1, W+1)`` arrays whose row sums give the prefix sums ``P`` of a row range (footnote 2)."""
    S = np.zeros((3, F.shape[1] + 1, F.shape[2] + 1))
    S[:, 1:, 1:] = np.cumsum(np.cumsum(F, axis=2), axis=1)  # integral images of F1, F2, F3
    # P[r, n][y] = Σ_{columns < y} (top strip of F1 + middle of F2 + bottom of F3)
    #            = −S1[r] + (S1 − S2)[r + a] + (S2 − S3)[r + b] + S3[r + n]
    return -S[0], S[0] - S[1], S[1] - S[2], S[2]


_CHUNK = 1 << 22  # row-range prefix sums held at once, in float64 elements (32 MB)
# Cost model of _best_gain's two exact methods for bounded widths (both give the same maximum, bit for bit):
# the per-column scan costs ~6 numpy calls per column, each ~_CALL_COST element-operations of overhead plus one
# per row range; the per-width method costs ~2 whole-array passes per allowed width. Measured on this machine.
_CALL_COST = 1000
_DIRECT_WIDTHS = 3


def _best_gain(PT, m_min, m_max):
    """Kadane's scan (footnote 1) in prefix form, across many row ranges at once.

    ``PT`` ``(W+1, R)``: column ``t`` is the prefix sum ``P`` of one row range over the columns ``0..W``. Returns
    ``(R,)``: ``max_j P[j] − min {P[i] : j − m_max ≤ i ≤ j − m_min}``, the exact best column-range score. One pass
    over the columns; the sliding-window minimum is van Herk / Gil-Werman's (blocks of the window length, suffix
    minima of each block precomputed), so both the free and the bounded jaw size cost O(W) per row range. When only
    a few widths are allowed, ``max_m max_j (P[j] − P[j − m])`` over the whole array, width by width, is faster
    (``O(W · (m_max − m_min + 1))`` per row range in far fewer numpy calls) and gives the same maximum.
    """
    K = PT.shape[0] - m_min  # candidate window ends k = j − m_min, for j = m_min .. W
    L = m_max - m_min + 1  # window length
    if L < K and L <= _DIRECT_WIDTHS * (1 + _CALL_COST / PT.shape[1]):
        # few allowed widths: one whole-array pass per width m beats a per-column loop of Python-level calls
        best = np.full(PT.shape[1], -np.inf)
        for m in range(m_min, m_max + 1):
            np.maximum(best, (PT[m:] - PT[:-m]).max(axis=0), out=best)
        return best
    suffix = None
    if L < K:  # bounded window: suffix minima within each block [qL, (q+1)L)
        suffix = PT[:K].copy()
        for k in range(K - 2, -1, -1):
            if (k + 1) % L:
                np.minimum(suffix[k], suffix[k + 1], out=suffix[k])
    run = PT[0].copy()  # minimum from the start of k's block to k
    best = np.full(PT.shape[1], -np.inf)
    low, gain = np.empty_like(run), np.empty_like(run)
    for k in range(K):
        if k % L == 0:
            run[:] = PT[k]
        else:
            np.minimum(run, PT[k], out=run)
        if suffix is not None and k >= L:
            np.minimum(run, suffix[k - L + 1], out=low)  # min P[k − L + 1 .. k]
            np.subtract(PT[k + m_min], low, out=gain)
        else:
            np.subtract(PT[k + m_min], run, out=gain)
        np.maximum(best, gain, out=best)
    return best


def _candidates_fast(F, n_range, m_range):
    """Best column range of every row range ``(r, n)``, ordered by ``n`` then ``r``.

    Returns ``(r, n, score, locate)``: arrays over the row ranges and a function ``locate(idx) -> (c, m)`` that
    recovers the column range of the candidates ``idx`` on demand (ties: the smallest end column, then the smallest
    start), so that only the candidates the selection looks at pay for it.
    """
    H, W = F.shape[1:]
    (n_min, n_max), (m_min, m_max) = n_range, m_range
    parts = _integral(F)
    neg_s1, d12, d23, s3 = (np.ascontiguousarray(p.T) for p in parts)  # (W+1, H+1): row ranges along axis 1
    heights = np.arange(n_min, n_max + 1)
    per_n = H - heights + 1
    # With t = n // 3 and n = 3t + e: a = t, b = 2t + e, so P(r, n) = U_t[r] + V_t[r + 2t + e] with
    # U_t[x] = −S1[x] + (S1 − S2)[x + t] and V_t[x] = (S2 − S3)[x] + S3[x + t]: one addition per height.
    budget = max(_CHUNK // (W + 1), int(per_n.max()))
    scores, lo = [], 0
    while lo < len(heights):
        hi = lo + 1
        while hi < len(heights) and per_n[lo:hi + 1].sum() <= budget:
            hi += 1
        PT = np.empty((W + 1, int(per_n[lo:hi].sum())))
        o, t_done, U, V = 0, None, None, None
        for g in heights[lo:hi]:
            g = int(g)
            t, R = g // 3, H - g + 1
            if t != t_done:
                U = neg_s1[:, :H + 1 - t] + d12[:, t:]
                V = d23[:, :H + 1 - t] + s3[:, t:]
                t_done = t
            np.add(U[:, :R], V[:, g - t:g - t + R], out=PT[:, o:o + R])
            o += R
        scores.append(_best_gain(PT, m_min, m_max))
        lo = hi
    r = np.concatenate([np.arange(R) for R in per_n])
    n = np.repeat(heights, per_n)
    cols = np.arange(W + 1)

    def locate(idx):
        rr, nn = r[idx], n[idx]
        t = nn // 3  # the same operations, in the same order, as the scan: the same floating-point P
        P = (parts[0][rr] + parts[1][rr + t]) + (parts[2][rr + nn - t] + parts[3][rr + nn])  # (len(idx), W+1)
        Q = _trailing_min(np.ascontiguousarray(P[:, :W + 1 - m_min].T), m_max - m_min + 1).T
        jj = np.argmax(P[:, m_min:] - Q, axis=1)  # ties: the smallest end j = jj + m_min
        low = Q[np.arange(len(jj)), jj]  # min of P over the allowed starts [j − m_max, j − m_min]
        # the first start at or after j − m_max where P attains it (ties: the smallest start; it is ≤ j − m_min)
        hit = P == low[:, None]
        if m_max < W:
            hit &= cols >= (jj + m_min - m_max)[:, None]
        c = np.argmax(hit, axis=1)
        return c, jj + m_min - c

    return r, n, np.concatenate(scores), locate


def _candidates_brute(F, n_range, m_range):
    """The same as :func:`_candidates_fast` by exhaustive enumeration: every row range, every column pair."""
    H, W = F.shape[1:]
    (n_min, n_max), (m_min, m_max) = n_range, m_range
    # scores[j, i] of column range [i, j), indexed so that a C-order argmax prefers the smallest end j, then the
    # smallest start i — the tie rule of the fast search.
    ends, begins = np.arange(W + 1)[:, None], np.arange(W + 1)[None, :]
    allowed = ((ends - begins) >= m_min) & ((ends - begins) <= m_max)
    rows = []
    for n in range(n_min, n_max + 1):
        a, b = strip_bounds(n)
        for r in range(H - n + 1):
            column = F[0, r:r + a].sum(axis=0) + F[1, r + a:r + b].sum(axis=0) + F[2, r + b:r + n].sum(axis=0)
            prefix = np.concatenate([[0.0], np.cumsum(column)])
            scores = np.where(allowed, prefix[:, None] - prefix[None, :], -np.inf)
            j, i = divmod(int(np.argmax(scores)), W + 1)
            rows.append((r, n, j, scores[j, i], i))
    r, n, j, score, i = (np.array(x) for x in zip(*rows, strict=True))
    return r, n, score, lambda idx: (i[idx], j[idx] - i[idx])


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU ``(N, M)`` of axis-aligned pixel rectangles ``a`` ``(N, 4)`` and ``b`` ``(M, 4)``, rows ``[r, c, n, m]``.

    Rectangles of one orientation are axis-aligned in its rotated image, so the overlap is exact:
    ``|A ∩ B| / |A ∪ B|`` with areas in pixels².
    """
    a = np.asarray(a, dtype=float).reshape(-1, 4)[:, None]
    b = np.asarray(b, dtype=float).reshape(-1, 4)[None]
    dr = np.minimum(a[..., 0] + a[..., 2], b[..., 0] + b[..., 2]) - np.maximum(a[..., 0], b[..., 0])
    dc = np.minimum(a[..., 1] + a[..., 3], b[..., 1] + b[..., 3]) - np.maximum(a[..., 1], b[..., 1])
    inter = np.maximum(dr, 0) * np.maximum(dc, 0)
    return inter / (a[..., 2] * a[..., 3] + b[..., 2] * b[..., 3] - inter)


def _clash(a: np.ndarray, b: np.ndarray, thr: float) -> np.ndarray:
    """``box_iou(a, b) > thr`` for int32 boxes ``(N, 4)``, ``(M, 4)``: the same exact intersections and unions
    (integers, exact for maps under 2³¹ pixels) and the same float64 division, the pairwise work done in place."""
    inter = np.minimum.outer(a[:, 0] + a[:, 2], b[:, 0] + b[:, 2])
    inter -= np.maximum.outer(a[:, 0], b[:, 0])
    np.maximum(inter, 0, out=inter)
    dc = np.minimum.outer(a[:, 1] + a[:, 3], b[:, 1] + b[:, 3])
    dc -= np.maximum.outer(a[:, 1], b[:, 1])
    np.maximum(dc, 0, out=dc)
    inter *= dc
    union = np.add.outer(a[:, 2] * a[:, 3], b[:, 2] * b[:, 3])
    union -= inter
    return inter / union > thr


def _select(cands, top, suppress, min_score=None):
    """The top ``top`` distinct candidates, best first (see :func:`max_sum_rectangles` for the rule)."""
    r, n, score, locate = cands
    order = np.argsort(-score, kind="stable")  # ties keep the candidate order (n, then r)
    if min_score is not None:  # lower candidates never change a decision about higher ones: cut them first
        order = order[: int(np.count_nonzero(score >= min_score))]

    def boxes_of(pos):  # integer boxes [r, c, n, m] of the sorted positions pos
        idx = order[pos]
        c, m = locate(idx)
        return np.column_stack([r[idx], c, n[idx], m]).astype(np.int32)

    if suppress is None:
        pos = np.arange(min(top, len(order)))
        return np.column_stack([boxes_of(pos).astype(float), score[order[pos]]])
    # Greedy suppression, block by block down the sorted list, so that the work is O(top · block) and not
    # O(top · all row ranges): a block's members are first checked against everything kept so far, then walked
    # in order with their pairwise IoU matrix.
    thr, block, start = float(suppress), max(2 * top, 128), 0
    kept_boxes, kept_scores = np.zeros((0, 4), np.int32), np.zeros(0)
    while start < len(order):
        pos = np.arange(start, min(start + block, len(order)))
        start += block
        boxes = boxes_of(pos)
        if len(kept_boxes):
            boxes_pos = np.flatnonzero(~_clash(kept_boxes, boxes, thr).any(axis=0))
            pos, boxes = pos[boxes_pos], boxes[boxes_pos]
        apart = ~_clash(boxes, boxes, thr)  # only among the survivors of the kept ones
        alive = np.ones(len(pos), bool)
        new = []
        for k in range(len(pos)):
            if alive[k]:
                new.append(k)
                if len(kept_scores) + len(new) == top:
                    break
                alive &= apart[k]
        kept_boxes = np.concatenate([kept_boxes, boxes[new]])
        kept_scores = np.concatenate([kept_scores, score[order[pos[new]]]])
        if len(kept_scores) >= top:
            break
    return np.column_stack([kept_boxes.astype(float), kept_scores])


def max_sum_rectangles(F: np.ndarray, n_range: tuple[int, int], m_range: tuple[int, int] | None = None,
                       top: int = 100, suppress: float | None = DEFAULT_SUPPRESS,
                       min_score: float | None = None) -> np.ndarray:
    """The best distinct three-strip rectangles of one orientation, exactly (Jiang 2011, §IV-D, §IV-E, fn. 1–2).

    A rectangle covers rows ``r .. r+n-1`` and columns ``c .. c+m-1`` (the Jiang form of
    :mod:`grasplib.rectangles`, in the image rotated for this orientation) and scores
    ``Σ F1`` over its top strip + ``Σ F2`` over its middle strip + ``Σ F3`` over its bottom strip, strips from
    :func:`strip_bounds`. For every row range ``(r, n)`` with ``n_min ≤ n ≤ n_max`` the search finds the exact best
    column range with ``m_min ≤ m ≤ m_max`` (ties: the smallest end column, then the smallest start). Those row-range
    winners are sorted by score and a greedy rule keeps the distinct ones: walking down the list, a candidate is
    kept unless its IoU with an already kept rectangle exceeds ``suppress`` (``None``: keep the plain top list;
    each row range contributes one rectangle, so they are still all different).

    Scores are differences of cumulative sums over the map, so their absolute rounding error is about 1e-16 times
    the largest partial sum: a penalty for forbidden pixels should be no larger than needed (e.g. just above what
    any allowed rectangle can score), not an arbitrary 1e6.

    Rectangles are never empty: on an all-negative map the best one is the least negative (at least ``n_min`` rows
    and ``max(1, m_min)`` columns), unlike footnote 1's scan, which may return the empty submatrix with score 0.

    Complexity: ``O(H·W)`` for the integral images, then ``O(N_n · H · W)`` for the ``N_n · H`` row ranges of the
    ``N_n = n_max − n_min + 1`` heights (each column score O(1) from cumulative sums, one Kadane pass with a prefix
    or sliding-window minimum per row range — or, when at most a few jaw sizes are allowed, one pass per size), i.e.
    ``O(H²W)`` when ``n`` is free — Jiang's ``O(n²m)``; brute force is ``O(N_n · H · W²)``. The column range of a
    row-range winner is recovered (``O(W)``) only for the candidates the selection looks at; the greedy
    suppression walks the sorted list in blocks of ``max(2·top, 128)``, testing each block against the kept
    rectangles and its survivors against each other. Numpy vectorises each step over all row ranges at once (held
    in chunks of at most 4M float64 values), so the Python-level loops run over columns and heights, never over
    rectangles.

    Parameters
    ----------
    F : float ndarray ``(3, H, W)``
        Per-pixel scores ``F1, F2, F3`` (Fig. 4): the first-step model's score of each pixel when it lies in the
        top / middle / bottom strip. Must be finite.
    n_range : (int, int)
        ``(n_min, n_max)``: rectangle heights in rows, i.e. the gripper's opening-width limits in pixels of the map.
        ``n_max`` above ``H`` is clipped to ``H``; ``n_min > H`` is an error. ``None`` for either end means 1 / ``H``.
    m_range : (int, int) or None
        ``(m_min, m_max)``: widths in columns, the jaw-size limits; ``None`` leaves them free as in the paper.
    top : int
        How many rectangles to return at most (Jiang's ``T`` = 100); fewer if fewer distinct ones exist.
    suppress : float in [0, 1] or None
        IoU threshold of the distinctness rule; the default 0.5 keeps neighbouring, partly overlapping candidates
        for the second step but drops the near-copies of each (one row shift of an ``n``-row rectangle has IoU
        ``(n−1)/(n+1)``).
    min_score : float or None
        Leave out rectangles scoring below this. Exact: the greedy rule decides in score order, so the result is
        the plain result cut at ``min_score``, only cheaper. A caller merging orientations into one top ``T`` can
        pass the ``T``-th best score found so far.

    Returns
    -------
    float ndarray ``(K, 5)``
        Rows ``[r, c, n, m, score]`` (integers stored as floats), ``score`` non-increasing, ``1 ≤ K ≤ top``
        (``K = 0`` only when ``min_score`` is above every rectangle).
    """
    F, nr, mr = _validate(F, n_range, m_range, top, suppress, min_score)
    return _select(_candidates_fast(F, nr, mr), top, suppress, min_score)


def brute_force(F: np.ndarray, n_range: tuple[int, int], m_range: tuple[int, int] | None = None,
                top: int = 100, suppress: float | None = DEFAULT_SUPPRESS,
                min_score: float | None = None) -> np.ndarray:
    """The exhaustive reference of :func:`max_sum_rectangles`, with the identical contract and result.

    Every row range and every allowed column range is scored (the row range's column scores by direct summation of
    its three strips, each column range then in O(1)): ``O(N_n · H · (n_max·W + W²))`` time, Jiang's ``O(n²m²)``.
    The same :func:`strip_bounds`, tie rule and distinctness rule apply. Parameters and return value as in
    :func:`max_sum_rectangles`.
    """
    F, nr, mr = _validate(F, n_range, m_range, top, suppress, min_score)
    return _select(_candidates_brute(F, nr, mr), top, suppress, min_score)


def scaling_table(sizes=(16, 32, 64, 128, 256), n_range=(3, 25), m_range=None, top: int = 100,
                  suppress: float | None = DEFAULT_SUPPRESS, repeats: int = 5, brute_budget_s: float = 20.0,
                  seed: int = 0) -> dict:
    """Measured wall time of the fast search and of brute force against map size (one orientation).

    For each ``size`` a ``(3, size, size)`` map of standard-normal scores (``np.random.default_rng(seed)``) is
    searched ``repeats`` times by each method; the median time is reported in milliseconds, with the check that the
    two results agree. Brute force is skipped (``None``) at a size once its predicted time — the last measured
    brute-force time scaled by the ratio of the work ``N_n·H·W²`` — exceeds ``brute_budget_s``; and it is timed
    with fewer repeats when one run takes more than a second (the repeats used are reported).

    Returns
    -------
    dict
        ``sizes``, ``fast_ms``, ``brute_ms`` (``None`` where skipped), ``brute_repeats``, ``ratio`` (brute/fast),
        ``agree`` (fast == brute: same rectangles and scores to 1e-9), ``n_range``, ``m_range``, ``top``,
        ``suppress``, ``repeats``, ``seed``.
    """
    rng = np.random.default_rng(seed)
    res = {"sizes": [], "fast_ms": [], "brute_ms": [], "brute_repeats": [], "ratio": [], "agree": [],
           "n_range": list(n_range), "m_range": None if m_range is None else list(m_range), "top": top,
           "suppress": suppress, "repeats": repeats, "seed": seed}
    last = None  # (work, seconds) of the last brute-force run

    def work(s):
        nr = min(n_range[1], s) - n_range[0] + 1
        return max(nr, 0) * s * s * s

    def timed(fn, F, k):
        times, out = [], None
        for _ in range(k):
            t0 = time.perf_counter()
            out = fn(F, n_range, m_range, top=top, suppress=suppress)
            times.append(time.perf_counter() - t0)
        return float(np.median(times)), out

    for s in sizes:
        F = rng.standard_normal((3, s, s))
        t_fast, fast = timed(max_sum_rectangles, F, repeats)
        t_brute, agree, k = None, None, 0
        predicted = None if last is None else last[1] * work(s) / last[0]
        if predicted is None or predicted <= brute_budget_s:
            k = repeats if predicted is None or predicted * repeats <= 1.0 else 1
            t_brute, brute = timed(brute_force, F, k)
            last = (work(s), t_brute)
            agree = bool(fast.shape == brute.shape and np.array_equal(fast[:, :4], brute[:, :4])
                         and np.allclose(fast[:, 4], brute[:, 4], rtol=0, atol=1e-9))
        res["sizes"].append(int(s))
        res["fast_ms"].append(round(1e3 * t_fast, 3))
        res["brute_ms"].append(None if t_brute is None else round(1e3 * t_brute, 3))
        res["brute_repeats"].append(k)
        res["ratio"].append(None if t_brute is None else round(t_brute / t_fast, 1))
        res["agree"].append(agree)
    return res
