"""Defuzzification plans: how one output's rule levels become a crisp value.

Each plan is built once per output when the engine is compiled and offers `scalar(levels, xs)` (one
evaluation, pure Python) and `vector(H, xs)` (a chunk of evaluations, numpy), both returning the
value and whether the output fell back to its default (nothing to defuzzify: no rule concluded on
it).

* `ExactPlan` — Mamdani outputs whose concluded terms are piecewise linear, with min or product
  implication and max or sum aggregation. The aggregated set is then piecewise linear too: its
  breakpoints are the terms' breakpoints plus, inside each interval between them, the crossings of
  the (clipped or scaled) term lines with each other and with the clip levels. Those crossings
  depend on the levels, so they are computed per evaluation; between consecutive breakpoints the set
  is linear and its area and first moment are integrated in closed form. Centroid, bisector and
  mean/smallest/largest of maximum are exact (up to floating point).
* `SampledPlan` — a discretisation: the aggregated set is sampled on N points of the output range
  and defuzzified the way one integrating engine does (`DISCRETISATIONS`):
    - "matlab": N evenly spaced points including both ends; centroid = sum(x*y) / sum(y), bisector
      = first point where the running sum reaches half, maxima among the samples;
    - "fuzzylite": the midpoints of N equal intervals (the midpoint rule); centroid as above,
      bisector = mean of the points where the running sum is nearest half, maxima among the
      positive samples;
    - "jfuzzylogic": N points from the minimum on, (max - min) / N apart, the maximum excluded;
      centroid as above, bisector by jFuzzyLogic's walk from both ends, maxima as fuzzylite;
    - "fuzzylite6": the points of "fuzzylite", with fuzzylite 6's own bisector (a walk from both
      ends, weighted back), mean of maximum (the middle of the first plateau) and smallest and
      largest of maximum, comparing with its tolerance of 1e-6. (The engine adds that a rule
      fires only above 1e-6, as fuzzylite's C++ engine has it.)
  Also the fallback of exact integration for any other Mamdani output (curved terms, other
  norms): "fine", 10001 points with the centroid integrated by the trapezoidal rule.
* `WeightedPlan` — Takagi-Sugeno outputs (constant / linear / singleton / function terms) and the
  weighted defuzzifiers: sum(w*z) / sum(w) (weighted average) or sum(w*z) (weighted sum); for
  Mamdani terms z is the term's own centroid (the "weighted centre of gravity"), or, for Tsukamoto,
  the x where the monotonic term reaches w.
"""

from __future__ import annotations

import bisect
import math
from itertools import combinations
from types import SimpleNamespace

import numpy as np

# Each integrating engine's usual number of points, when neither the caller nor the file says.
DISCRETISATIONS = {"matlab": 101, "fuzzylite": 1000, "fuzzylite6": 100, "jfuzzylogic": 1000}
# fuzzylite 6's tolerance when it compares two degrees
FUZZYLITE6_TOLERANCE = 1e-6


def _pl_limits(points, x0, x1):
    """Values at x0 (from the right) and x1 (from the left) of the linear piece spanning (x0,
    x1)."""
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    m = 0.5 * (x0 + x1)
    j = bisect.bisect_right(xs, m) - 1
    if j < 0:
        return ys[0], ys[0]
    if j >= len(xs) - 1:
        return ys[-1], ys[-1]
    slope = (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j])
    return ys[j] + slope * (x0 - xs[j]), ys[j] + slope * (x1 - xs[j])


def segments_defuzz(method: str, segs) -> float:
    """Defuzzify a piecewise-linear set given as segments (x0, x1, y0, y1); NaN if it has no
    area."""
    if method == "centroid":
        area = moment = 0.0
        for x0, x1, y0, y1 in segs:
            w = x1 - x0
            area += w * (y0 + y1)
            moment += w * (x0 * (2 * y0 + y1) + x1 * (y0 + 2 * y1))
        return moment / (3.0 * area) if area > 0 else math.nan
    if method == "bisector":
        total = sum((x1 - x0) * (y0 + y1) for x0, x1, y0, y1 in segs) * 0.5
        if total <= 0:
            return math.nan
        half = 0.5 * total
        acc = 0.0
        for x0, x1, y0, y1 in segs:
            w = x1 - x0
            a = w * (y0 + y1) * 0.5
            if a > 0 and acc + a >= half:
                return x0 + _solve_partial_area(half - acc, w, y0, y1)
            acc += a
        return segs[-1][1]
    ymax = max(max(y0, y1) for _, _, y0, y1 in segs) if segs else 0.0
    if ymax <= 0:
        return math.nan
    tol = 1e-12 * ymax
    xs_at_max = [x for x0, x1, y0, y1 in segs for x, y in ((x0, y0), (x1, y1)) if y >= ymax - tol]
    som, lom = min(xs_at_max), max(xs_at_max)
    if method == "som":
        return som
    if method == "lom":
        return lom
    length = mid = 0.0
    for x0, x1, y0, y1 in segs:
        if y0 >= ymax - tol and y1 >= ymax - tol and x1 > x0:
            length += x1 - x0
            mid += (x1 - x0) * 0.5 * (x0 + x1)
    return mid / length if length > 0 else 0.5 * (som + lom)


def _solve_partial_area(r, w, y0, y1):
    """t in [0, w] with integral_0^t of the line from y0 to y1 equal to r (stable quadratic
    root)."""
    a = (y1 - y0) / (2.0 * w)
    disc = max(y0 * y0 + 4.0 * a * r, 0.0)
    den = y0 + math.sqrt(disc)
    return 2.0 * r / den if den > 0 else 0.0


class ExactPlan:
    exact = True

    def __init__(self, output, terms, implication: str, aggregation: str):
        self.method = output.defuzzifier
        self._is_centroid = self.method == "centroid"
        self.default = output.default
        self.prod = implication == "prod"
        self.sum = aggregation == "sum"
        lo, hi = output.minimum, output.maximum
        cuts = {lo, hi}
        for t in terms:
            cuts.update(x for x, _ in t.points() if lo < x < hi)
        X = sorted(cuts)
        self.X = X
        K = len(X) - 1
        P = len(terms)
        A = np.zeros((P, K))
        D = np.zeros((P, K))
        for p, t in enumerate(terms):
            pts = t.points()
            for k in range(K):
                a, b = _pl_limits(pts, X[k], X[k + 1])
                A[p, k], D[p, k] = a, b - a
        self.A, self.D = A, D
        # scalar tables: per interval, (piece, a, d) of pieces not identically zero there
        self.rel = [
            [(p, float(A[p, k]), float(D[p, k])) for p in range(P) if A[p, k] or D[p, k]]
            for k in range(K)
        ]
        self.W = [X[k + 1] - X[k] for k in range(K)]
        self._iv = [(X[k], self.W[k], tuple(self.rel[k])) for k in range(K) if self.rel[k]]
        nonzero = [k for k in range(K) if self.rel[k]]
        self._only = {k: self.rel[k][0][0] for k in nonzero if len(self.rel[k]) == 1}
        self._single = self._build_single([k for k in nonzero if k in self._only])
        self._multi = self._build_vector([k for k in nonzero if k not in self._only])
        self._full = self._build_vector(list(range(K)))

    # ------------------------------------------------------------------ scalar
    def _interval_points(self, act):
        """Sorted s in (0, 1) where the aggregate of `act` lines [(h, a, d)] may bend."""
        if self.prod:
            lines = [(h * a, h * d) for h, a, d in act]
            pairs = [] if self.sum else combinations(lines, 2)
        else:
            mus = [(a, d) for _, a, d in act]
            hs = [(h, 0.0) for h, _, _ in act]
            pairs = list(zip(mus, hs, strict=True)) if self.sum else combinations(mus + hs, 2)
        cuts = []
        for (a1, d1), (a2, d2) in pairs:
            den = d1 - d2
            if den != 0.0:
                s = (a2 - a1) / den
                if 0.0 < s < 1.0:
                    cuts.append(s)
        cuts.sort()
        return cuts

    def _value(self, act, s):
        if self.prod:
            vals = [h * (a + d * s) for h, a, d in act]
        else:
            vals = [min(h, a + d * s) for h, a, d in act]
        return sum(vals) if self.sum else max(vals)

    def segments(self, levels, full=False):
        segs = []
        X, W = self.X, self.W
        for k, rel in enumerate(self.rel):
            act = [(levels[p], a, d) for p, a, d in rel if levels[p] > 0.0]
            x0, w = X[k], W[k]
            if not act:
                if full:
                    segs.append((x0, x0 + w, 0.0, 0.0))
                continue
            if len(act) == 1 and not self.prod:
                h, a, d = act[0]
                ss = [0.0]
                if d:
                    s = (h - a) / d
                    if 0.0 < s < 1.0:
                        ss.append(s)
                ss.append(1.0)
                ys = [min(h, a + d * s) for s in ss]
            else:
                ss = [0.0, *self._interval_points(act), 1.0]
                ys = [self._value(act, s) for s in ss]
            prev_x, prev_y = x0, ys[0]
            for s, y in zip(ss[1:], ys[1:], strict=True):
                x = x0 + w * s
                segs.append((prev_x, x, prev_y, y))
                prev_x, prev_y = x, y
        return segs

    def _centroid(self, levels):
        """Exact centroid, accumulating area and moment per interval in its own s in [0, 1]."""
        area = moment = 0.0
        for x0, w, rel in self._iv:
            if len(rel) == 1 and not self.prod:
                p, a, d = rel[0]
                h = levels[p]
                if h <= 0.0:
                    continue
                b = a + d
                if a <= h and b <= h:
                    i0 = 0.5 * (a + b)
                    i1 = (a + 2.0 * b) / 6.0
                elif a >= h and b >= h:
                    i0 = h
                    i1 = 0.5 * h
                else:
                    s = (h - a) / d
                    if a < h:  # rises through h at s
                        i0 = 0.5 * s * (a + h) + (1.0 - s) * h
                        i1 = s * s * (a + 2.0 * h) / 6.0 + 0.5 * h * (1.0 - s * s)
                    else:  # falls through h at s
                        i0 = s * h + 0.5 * (1.0 - s) * (h + b)
                        i1 = 0.5 * h * s * s + (1.0 - s) * (s * (2.0 * h + b) + (h + 2.0 * b)) / 6.0
            else:
                act = [(levels[p], a, d) for p, a, d in rel if levels[p] > 0.0]
                if not act:
                    continue
                ss = [0.0, *self._interval_points(act), 1.0]
                ys = [self._value(act, s) for s in ss]
                i0 = i1 = 0.0
                for j in range(len(ss) - 1):
                    sa, sb, ya, yb = ss[j], ss[j + 1], ys[j], ys[j + 1]
                    i0 += 0.5 * (sb - sa) * (ya + yb)
                    i1 += (sb - sa) * (sa * (2.0 * ya + yb) + sb * (ya + 2.0 * yb)) / 6.0
            area += w * i0
            moment += w * (x0 * i0 + w * i1)
        return moment / area if area > 0.0 else math.nan

    def scalar(self, levels, xs, env=None):
        if self._is_centroid:
            v = self._centroid(levels)
        else:
            v = segments_defuzz(self.method, self.segments(levels))
        if v != v:
            return self.default, True
        return v, False

    def trace(self, levels):
        segs = self.segments(levels, full=True)
        x = [segs[0][0]] + [s[1] for s in segs]
        y = [segs[0][2]] + [s[3] for s in segs]
        return np.array(x), np.array(y)

    # ------------------------------------------------------------------ vector
    def _build_vector(self, ks):
        """Column layout of the breakpoint path over intervals `ks`: per interval, s = 0, the
        crossings known in advance, the crossings that depend on the levels, then s = 1."""
        A, D = self.A, self.D
        P = A.shape[0]
        static_cols = {}  # interval -> crossings known in advance
        dyn = []  # (interval, kind, pieces): "mh" (line of p vs level of q), "pp" (scaled p vs q)
        for k in ks:
            rel = [p for p in range(P) if A[p, k] or D[p, k]]
            st = []
            if self.prod:
                if not self.sum:
                    for p, q in combinations(rel, 2):
                        if D[p, k] or D[q, k]:
                            dyn.append((k, "pp", (p, q)))
            else:
                for p in rel:
                    if D[p, k]:
                        dyn.append((k, "mh", (p, p)))
                if not self.sum:
                    for p, q in combinations(rel, 2):
                        den = D[p, k] - D[q, k]
                        if den:
                            s = (A[q, k] - A[p, k]) / den
                            if 0.0 < s < 1.0:
                                st.append(s)
                    for p in rel:
                        for q in rel:
                            if q != p and D[p, k]:
                                dyn.append((k, "mh", (p, q)))
            static_cols[k] = st
        n_dyn = dict.fromkeys(ks, 0)
        for k, _, _ in dyn:
            n_dyn[k] += 1
        starts, ends, col_k, static_idx, static_val = {}, {}, [], [], []
        q = 0
        for k in ks:
            starts[k] = q
            col_k.append(k)
            q += 1
            for s in static_cols[k]:
                static_idx.append(q)
                static_val.append(s)
                col_k.append(k)
                q += 1
            q += n_dyn[k]
            col_k.extend([k] * n_dyn[k])
            ends[k] = q
            col_k.append(k)
            q += 1
        fill = {k: starts[k] + 1 + len(static_cols[k]) for k in ks}
        dyn_cols = []
        for k, _, _ in dyn:
            dyn_cols.append(fill[k])
            fill[k] += 1
        cols = np.array(col_k, dtype=int)
        X = np.array(self.X)
        lay = SimpleNamespace(Q=q)
        lay.one_cols = np.array([ends[k] for k in ks], dtype=int)
        lay.static_idx = np.array(static_idx, dtype=int)
        lay.static_val = np.array(static_val)
        lay.sort_blocks = [(starts[k] + 1, ends[k]) for k in ks if ends[k] - starts[k] - 1 >= 2]
        lay.Aq = A[:, cols]
        lay.Dq = D[:, cols]
        lay.X0q = X[:-1][cols]
        lay.Wq = np.diff(X)[cols]
        left = np.array([c for k in ks for c in range(starts[k], ends[k])], dtype=int)
        lay.L, lay.R = left, left + 1
        mh = [(c, k, pq) for c, (k, kind, pq) in zip(dyn_cols, dyn, strict=True) if kind == "mh"]
        lay.mh_cols = np.array([c for c, _, _ in mh], dtype=int)
        lay.mh_q = np.array([pq[1] for _, _, pq in mh], dtype=int)
        lay.mh_a = np.array([A[pq[0], k] for _, k, pq in mh])
        lay.mh_d = np.array([D[pq[0], k] for _, k, pq in mh])
        pp = [(c, k, pq) for c, (k, kind, pq) in zip(dyn_cols, dyn, strict=True) if kind == "pp"]
        lay.pp_cols = np.array([c for c, _, _ in pp], dtype=int)
        lay.pp_p = np.array([pq[0] for _, _, pq in pp], dtype=int)
        lay.pp_q = np.array([pq[1] for _, _, pq in pp], dtype=int)
        lay.pp_ap = np.array([A[pq[0], k] for _, k, pq in pp])
        lay.pp_dp = np.array([D[pq[0], k] for _, k, pq in pp])
        lay.pp_aq = np.array([A[pq[1], k] for _, k, pq in pp])
        lay.pp_dq = np.array([D[pq[1], k] for _, k, pq in pp])
        return lay

    def _build_single(self, ks):
        """Intervals where a single term is non-zero: integrals in closed form, grouped by slope."""
        groups = []
        X = np.array(self.X)
        for sign in (1, -1, 0):
            cols = [k for k in ks if np.sign(self.D[self._only[k], k]) == sign]
            if not cols:
                continue
            g = SimpleNamespace(sign=sign)
            g.piece = np.array([self._only[k] for k in cols], dtype=int)
            g.a = self.A[g.piece, cols]
            g.d = self.D[g.piece, cols]
            g.inv_d = np.where(g.d != 0, 1.0 / np.where(g.d != 0, g.d, 1.0), 0.0)
            w = np.diff(X)[cols]
            g.w_area = w
            g.w_x0 = w * X[:-1][cols]
            g.w2 = w * w
            groups.append(g)
        return groups

    def _single_integrals(self, H):
        n = H.shape[0]
        area = np.zeros(n)
        moment = np.zeros(n)
        for g in self._single:
            h = H[:, g.piece]
            a, d = g.a, g.d
            if self.prod:
                i0 = h * (a + 0.5 * d)
                i1 = h * (0.5 * a + d / 3.0)
            elif g.sign == 0:
                i0 = np.minimum(h, a)
                i1 = 0.5 * i0
            else:
                c = np.clip((h - a) * g.inv_d, 0.0, 1.0)
                c2 = c * c
                if g.sign > 0:  # the line is below the level on [0, c]
                    i0 = c * (a + 0.5 * d * c) + h * (1.0 - c)
                    i1 = c2 * (0.5 * a + d * c / 3.0) + 0.5 * h * (1.0 - c2)
                else:  # the line is above the level on [0, c]
                    i0 = h * c + a * (1.0 - c) + 0.5 * d * (1.0 - c2)
                    i1 = 0.5 * h * c2 + 0.5 * a * (1.0 - c2) + d * (1.0 - c2 * c) / 3.0
            area += i0 @ g.w_area
            moment += i0 @ g.w_x0 + i1 @ g.w2
        return area, moment

    def _points(self, H, lay):
        n = H.shape[0]
        S = np.zeros((n, lay.Q))
        S[:, lay.one_cols] = 1.0
        if lay.static_idx.size:
            S[:, lay.static_idx] = lay.static_val
        with np.errstate(divide="ignore", invalid="ignore"):
            if lay.mh_cols.size:
                s = (H[:, lay.mh_q] - lay.mh_a) / lay.mh_d
                S[:, lay.mh_cols] = np.where((s > 0.0) & (s < 1.0), s, 0.0)
            if lay.pp_cols.size:
                hp, hq = H[:, lay.pp_p], H[:, lay.pp_q]
                s = (hq * lay.pp_aq - hp * lay.pp_ap) / (hp * lay.pp_dp - hq * lay.pp_dq)
                S[:, lay.pp_cols] = np.where((s > 0.0) & (s < 1.0), s, 0.0)
        for a, b in lay.sort_blocks:
            S[:, a:b] = np.sort(S[:, a:b], axis=1)
        y = np.zeros((n, lay.Q))
        for p in range(H.shape[1]):
            v = lay.Aq[p] + lay.Dq[p] * S
            h = H[:, p : p + 1]
            v = v * h if self.prod else np.minimum(v, h)
            y = y + v if self.sum else np.maximum(y, v)
        x = lay.X0q + lay.Wq * S
        return x, y

    def vector(self, H, xs, env=None):
        if H.shape[1] == 0:
            n = H.shape[0]
            return np.full(n, self.default), np.ones(n, dtype=bool)
        if self.method == "centroid":
            area, moment = self._single_integrals(H)
            if self._multi.Q:
                x, y = self._points(H, self._multi)
                x0, x1, y0, y1 = (
                    x[:, self._multi.L],
                    x[:, self._multi.R],
                    y[:, self._multi.L],
                    y[:, self._multi.R],
                )
                dx = x1 - x0
                area = area + 0.5 * (dx * (y0 + y1)).sum(axis=1)
                moment = moment + (dx * (x0 * (2 * y0 + y1) + x1 * (y0 + 2 * y1))).sum(axis=1) / 6.0
            ok = area > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(ok, moment / area, self.default), ~ok
        lay = self._full
        x, y = self._points(H, lay)
        x0, x1, y0, y1 = x[:, lay.L], x[:, lay.R], y[:, lay.L], y[:, lay.R]
        dx = x1 - x0
        parts = dx * (y0 + y1)
        area = parts.sum(axis=1)
        ok = area > 0
        if self.method == "bisector":
            cum = np.cumsum(parts, axis=1)
            half = 0.5 * area[:, None]
            idx = np.argmax(cum >= half, axis=1)[:, None]
            before = np.take_along_axis(cum - parts, idx, 1)[:, 0]
            r = 0.5 * (half[:, 0] - before)
            w = np.take_along_axis(dx, idx, 1)[:, 0]
            a0 = np.take_along_axis(y0, idx, 1)[:, 0]
            a1 = np.take_along_axis(y1, idx, 1)[:, 0]
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = np.where(w > 0, (a1 - a0) / (2.0 * np.where(w > 0, w, 1.0)), 0.0)
                den = a0 + np.sqrt(np.maximum(a0 * a0 + 4.0 * slope * r, 0.0))
                t = np.where(den > 0, 2.0 * r / den, 0.0)
            v = np.take_along_axis(x0, idx, 1)[:, 0] + t
        else:
            ymax = y.max(axis=1, keepdims=True)
            at_max = y >= ymax - 1e-12 * ymax
            som = np.where(at_max, x, np.inf).min(axis=1)
            lom = np.where(at_max, x, -np.inf).max(axis=1)
            if self.method == "som":
                v = som
            elif self.method == "lom":
                v = lom
            else:
                plateau = at_max[:, lay.L] & at_max[:, lay.R]
                length = np.where(plateau, dx, 0.0)
                tot = length.sum(axis=1)
                with np.errstate(divide="ignore", invalid="ignore"):
                    mom = (length * 0.5 * (x0 + x1)).sum(axis=1) / tot
                v = np.where(tot > 0, mom, 0.5 * (som + lom))
        return np.where(ok, v, self.default), ~ok


def sampled_defuzz(method: str, x, y, weights=None, mode: str = "matlab"):
    """Defuzzify sampled sets y (n, R) on points x (R,) as the engine `mode` does; NaN where
    empty.

    With `weights` (trapezoidal-rule weights) the centroid integrates instead of summing, which is
    what the fine-grid fallback uses: its error then shrinks with the square of the spacing.
    """
    total = y.sum(axis=1)
    ok = total > 0
    if mode == "fuzzylite6" and method != "centroid":
        v = np.array([_fuzzylite6(method, x, row) for row in y])
        return np.where(ok, v, np.nan), ok
    with np.errstate(divide="ignore", invalid="ignore"):
        if method == "centroid":
            v = (y @ x) / total if weights is None else (y @ (weights * x)) / (y @ weights)
        elif method == "bisector":
            v = _bisector(mode, x, y, total)
        else:
            peak = y.max(axis=1, keepdims=True)
            at_max = (y == peak) & (y > 0) if mode != "matlab" else y == peak
            if method == "som":
                v = x[np.argmax(at_max, axis=1)]
            elif method == "lom":
                v = x[len(x) - 1 - np.argmax(at_max[:, ::-1], axis=1)]
            else:
                v = (at_max * x).sum(axis=1) / at_max.sum(axis=1)
    return np.where(ok, v, np.nan), ok


def _bisector(mode, x, y, total):
    if mode == "fuzzylite":
        # the points where the running sum is nearest half the area, averaged
        gap = np.abs(np.cumsum(y, axis=1) / total[:, None] - 0.5)
        nearest = gap == gap.min(axis=1, keepdims=True)
        return (nearest * x).sum(axis=1) / nearest.sum(axis=1)
    if mode == "jfuzzylogic":
        return np.array([_jfuzzylogic_walk(x, row) for row in y])
    cs = np.cumsum(y, axis=1)
    return x[np.argmax(cs >= 0.5 * total[:, None], axis=1)]


def _jfuzzylogic_walk(x, values) -> float:
    """jFuzzyLogic's centre of area: add the next sample to the lighter side until the ends meet
    (the first and last samples never count)."""
    low, high = 0, len(values) - 1
    left = right = 0.0
    while low < high:
        if left <= right:
            low += 1
            left += values[low]
        else:
            high -= 1
            right += values[high]
    return x[low] if left > 0 else math.nan


def _fuzzylite6(method: str, x, y) -> float:
    """fuzzylite 6's bisector and maxima over the samples y at the midpoints x, step by step."""
    tol = FUZZYLITE6_TOLERANCE
    if method == "bisector":
        n = len(x)
        low = high = 0
        left = right = 0.0
        x_left, x_right = x[0], x[-1]
        for _ in range(n):
            if left <= right or abs(left - right) < tol:
                x_left = x[low]
                left += y[low]
                low += 1
            else:
                x_right = x[n - 1 - high]
                right += y[n - 1 - high]
                high += 1
        total = left + right
        return (left * x_right + right * x_left) / total if total else math.nan
    peak = -1.0
    first = last = x[0]
    plateau = False
    for xi, yi in zip(x, y, strict=True):
        above = yi > peak and abs(yi - peak) >= tol
        level = abs(yi - peak) < tol
        if method == "som":
            if above:
                first, peak = xi, yi
        elif method == "lom":
            if above or level:
                last, peak = xi, yi
        elif above:
            peak, first, last, plateau = yi, xi, xi, True
        elif plateau and level:
            last = xi
        elif yi < peak:
            plateau = False
    return {"som": first, "lom": last}.get(method, 0.5 * (first + last))


def sample_points(mode: str, minimum: float, maximum: float, resolution: int):
    """Where the engine `mode` samples an output range, and the trapezoidal weights if it
    integrates."""
    if mode in ("fuzzylite", "fuzzylite6"):
        dx = (maximum - minimum) / resolution
        return minimum + (np.arange(resolution) + 0.5) * dx, None
    if mode == "jfuzzylogic":
        return minimum + np.arange(resolution) * ((maximum - minimum) / resolution), None
    x = np.linspace(minimum, maximum, int(resolution))
    if mode == "fine":
        weights = np.ones_like(x)
        weights[[0, -1]] = 0.5
        return x, weights
    return x, None


class SampledPlan:
    exact = False

    def __init__(self, output, terms, implication, aggregation, resolution: int, mode: str):
        self.method = output.defuzzifier
        self.default = output.default
        self.impl = implication
        self.agg = aggregation
        self.mode = mode
        self.x, self.weights = sample_points(mode, output.minimum, output.maximum, resolution)
        self.mu = np.array([t.membership(self.x) for t in terms]).reshape(len(terms), -1)
        self.chunk = max(1, (1 << 20) // len(self.x))

    def _sets(self, H):
        y = None
        for p in range(H.shape[1]):
            v = self.impl.compute(H[:, p : p + 1], self.mu[p])
            y = v if y is None else self.agg.compute(y, v)
        return y

    def vector(self, H, xs, env=None):
        n = H.shape[0]
        out = np.empty(n)
        ok = np.empty(n, dtype=bool)
        for i in range(0, n, self.chunk):
            v, good = sampled_defuzz(
                self.method, self.x, self._sets(H[i : i + self.chunk]), self.weights, self.mode
            )
            out[i : i + self.chunk] = v
            ok[i : i + self.chunk] = good
        ok &= ~np.isnan(out)
        return np.where(ok, out, self.default), ~ok

    def scalar(self, levels, xs, env=None):
        v, d = self.vector(np.array([levels], dtype=float), None)
        return float(v[0]), bool(d[0])

    def trace(self, levels):
        return self.x.copy(), self._sets(np.array([levels], dtype=float))[0]


def tsukamoto6(t, w, lo: float, hi: float):
    """fuzzylite 6's inverses of monotonic terms, as it computed them (and published its numbers
    with): a sigmoid at 0 or 1 goes to the end of the range; a concave term inverts its own
    membership of w; an S or Z shape takes whichever of two candidates lands nearer w."""
    tol = FUZZYLITE6_TOLERANCE
    p = t.params
    with np.errstate(all="ignore"):
        if t.kind == "sigmoid":
            a, c = p
            up = a >= 0
            inner = c + np.log(1.0 / w - 1.0) / -a
            return np.where(
                np.abs(w - 1.0) < tol,
                hi if up else lo,
                np.where(np.abs(w) < tol, lo if up else hi, inner),
            )
        if t.kind == "concave":
            i, e = p
            return (i - e) / t.membership(w) + 2.0 * e - i
        if t.kind in ("sshape", "zshape"):
            s, e = p
            d2 = (e - s) ** 2
            rising, falling = np.sqrt(0.5 * w * d2), np.sqrt(-0.5 * (w - 1.0) * d2)
            a = s + (rising if t.kind == "sshape" else falling)
            b = e + (falling if t.kind == "sshape" else rising)
            nearer_a = np.abs(w - t.membership(a)) < np.abs(w - t.membership(b))
            return np.where(nearer_a, a, b)
    return t.tsukamoto(w)


class WeightedPlan:
    """Weighted average / sum of per-piece values z: constants, linear or function terms, term
    centroids, or a monotonic term's inverse (Tsukamoto)."""

    exact = True

    def __init__(self, output, zs):
        self.method = output.defuzzifier
        self.default = output.default
        # floats, ("tsukamoto", term), or Linear / Function terms evaluated per evaluation
        self.zs = zs
        self.const = np.array([z if isinstance(z, float) else 0.0 for z in zs])
        self.varying = [(i, z) for i, z in enumerate(zs) if not isinstance(z, float)]
        self.needs_env = any(getattr(z, "kind", "") == "function" for _, z in self.varying)

    def _value(self, z, w, xs, env):
        if isinstance(z, tuple):
            if z[0] == "tsukamoto6":
                return tsukamoto6(z[1], np.asarray(w, dtype=float), z[2], z[3])
            return z[1].tsukamoto(w)
        if z.kind == "linear":
            return z.value(xs)
        return z.value(env)

    def scalar(self, levels, xs, env=None):
        den = 0.0
        num = 0.0
        for i, h in enumerate(levels):
            z = self.zs[i]
            if not isinstance(z, float):
                # a piece no rule fired has no value to weigh (a Tsukamoto inverse at 0 is inf)
                z = float(self._value(z, h, xs, env)) if h > 0.0 else 0.0
            den += h
            num += h * z
        if den <= 0:
            return self.default, True
        return (num / den if self.method == "weighted_average" else num), False

    def vector(self, H, xs, env=None):
        if self.varying:
            Z = np.broadcast_to(self.const, H.shape).copy()
            with np.errstate(all="ignore"):
                for i, z in self.varying:
                    fired = H[:, i] > 0.0
                    Z[:, i] = np.where(fired, self._value(z, H[:, i], xs, env), 0.0)
                num = (H * Z).sum(axis=1)
        else:
            num = H @ self.const
        den = H.sum(axis=1)
        ok = den > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            v = num / den if self.method == "weighted_average" else num
        return np.where(ok, v, self.default), ~ok

    def trace(self, levels):
        return None
