"""Set cover: the fewest columns (orientations, tool directions) whose rows (cells) cover every row.

`greedy_cover` is Chvatal's greedy, the paper's choice (an upper bound). `minimum_covers` proves the
minimum: directly when one column covers every row, or when greedy needs two and no single column
suffices; otherwise with an integer program solved by HiGHS (scipy.optimize.milp) after the
classic reductions:
identical rows merged, rows implied by a subset row dropped, columns whose rows another column also
covers dropped (equal columns keep one representative). It then enumerates further minimum covers
with no-good cuts, as the paper compares several MINORI solutions (figure 7).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import Bounds, LinearConstraint, milp

from ..errors import InputError

TIME_LIMIT_S = 60.0


@dataclass
class Cover:
    """A minimum set cover, further covers of its size, Chvatal's greedy cover and the solver's
    proof."""
    columns: list                   # one minimum cover, column indices of the input matrix
    alternatives: list              # further covers of the same size (lists of columns)
    greedy: list                    # Chvatal's greedy cover
    proven: bool                    # HiGHS proved len(columns) minimal
    lower_bound: float              # the solver's dual bound on the cover size
    reduced_shape: tuple            # rows x columns left after the reductions
    notes: list = field(default_factory=list)

    @property
    def size(self) -> int:
        return len(self.columns)

    @property
    def solutions(self) -> list:
        return [self.columns] + self.alternatives


def _check(matrix) -> np.ndarray:
    A = np.asarray(matrix, dtype=bool)
    if A.ndim != 2 or not A.size:
        raise InputError("the set-cover matrix is empty", None, "give at least one row and column")
    if not A.any(axis=1).all():
        raise InputError(f"{int((~A.any(axis=1)).sum())} rows no column covers", None,
                         "drop the rows nothing covers (unreachable cells) before covering")
    return A


def greedy_cover(matrix, weights=None) -> list:
    """Chvatal's greedy: repeatedly take the column covering the most uncovered row weight."""
    A = _check(matrix)
    w = np.ones(len(A)) if weights is None else np.asarray(weights, dtype=np.float64)
    uncovered = np.ones(len(A), dtype=bool)
    chosen = []
    while uncovered.any():
        # The count term keeps rows of zero weight (slivers) from stalling the loop.
        gain = (w * uncovered) @ A + 1e-9 * max(float(w.max()), 1.0) * (uncovered @ A)
        best = int(np.argmax(gain))
        chosen.append(best)
        uncovered &= ~A[:, best]
    return chosen


def reduce_matrix(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(reduced matrix, original index of each kept column) with the same minimum cover size."""
    rows = np.unique(A, axis=0)                                   # identical rows merged
    sizes = rows.sum(axis=1)
    inter = rows.astype(np.float32) @ rows.T.astype(np.float32)   # |row_i & row_j|
    # Row i is implied when some other row j is a subset of it (covering j covers i).
    subset_of_i = (inter == sizes[None, :]) & (sizes[None, :] < sizes[:, None])
    rows = rows[~subset_of_i.any(axis=1)]
    columns = rows.T
    counts = columns.sum(axis=1)
    inter = columns.astype(np.float32) @ columns.T.astype(np.float32)
    contained = inter == counts[:, None]            # column i's rows all in column j's
    strictly = contained & (counts[None, :] > counts[:, None])
    equal = contained & (counts[None, :] == counts[:, None])
    first_of_equal = np.argmax(equal, axis=1)       # the lowest index of each group of equals
    keep = ~strictly.any(axis=1) & (first_of_equal == np.arange(len(columns))) & (counts > 0)
    return rows[:, keep], np.flatnonzero(keep)


def _solve(A: np.ndarray, size: int | None, forbidden: list, time_limit: float):
    n = A.shape[1]
    constraints = [LinearConstraint(A.astype(np.float64), lb=1.0)]
    if size is not None:
        constraints.append(LinearConstraint(np.ones((1, n)), lb=size, ub=size))
    for solution in forbidden:
        row = np.zeros((1, n))
        row[0, solution] = 1.0
        constraints.append(LinearConstraint(row, ub=len(solution) - 1))
    result = milp(np.ones(n), constraints=constraints, integrality=np.ones(n), bounds=Bounds(0, 1),
                  options={"time_limit": time_limit, "disp": False})
    if result.x is None:
        return None, result
    return sorted(np.flatnonzero(result.x > 0.5).tolist()), result


def _other_pairs(A: np.ndarray, best: list, count: int, pair_cost=None, original=None) -> list:
    """Further covers by two columns, found directly (every pair at once, one matrix product).
    `count` of them shared out over the orderings, each cheapest first: the most rows covered twice, then
    each `pair_cost(columns_i, columns_j)` given (a function of the original columns, or a list of
    them); no cover shares a column with one taken before it."""
    missing = (~A).astype(np.float32)
    uncovered = missing.T @ missing                   # rows neither column of a pair covers
    i, j = np.nonzero(np.triu(uncovered == 0, k=1))
    costs = [-(A[:, i] & A[:, j]).sum(axis=0)]
    extra = [] if pair_cost is None else pair_cost if isinstance(pair_cost, (list, tuple)) else [pair_cost]
    costs += [cost(original[i], original[j]) for cost in extra]
    taken, used = [], set(best)
    for n, cost in enumerate(costs):
        found, share = 0, -(-(count - len(taken)) // (len(costs) - n))   # ceil of what is left
        for k in np.argsort(cost, kind="stable"):
            if found >= share:
                break
            if i[k] in used or j[k] in used:
                continue
            taken.append([int(i[k]), int(j[k])])
            used.update((int(i[k]), int(j[k])))
            found += 1
    return taken


def minimum_covers(matrix, alternatives: int = 4, weights=None, time_limit: float = TIME_LIMIT_S,
                   pair_cost=None) -> Cover:
    """A proven minimum cover and up to `alternatives` more of the same size (covers by two
    columns ordered by `pair_cost`, see _other_pairs)."""
    A = _check(matrix)
    greedy = greedy_cover(A, weights)
    reduced, original = reduce_matrix(A)
    notes = []
    full = np.flatnonzero(reduced.all(axis=0))
    if len(full) or len(greedy) == 2:
        # One column covering everything is minimal; otherwise a cover by two, as greedy found,
        # is minimal because no single column covers every row: proven without the solver.
        if len(full):
            solutions = [[int(c)] for c in full[: alternatives + 1]]
        else:
            solutions = [sorted(int(c) for c in np.flatnonzero(np.isin(original, greedy)))]
            if len(solutions[0]) != 2:  # a greedy column was dominated: take its dominator's pair
                solutions = [_other_pairs(reduced, [], 1, pair_cost, original)[0]]
            solutions += _other_pairs(reduced, solutions[0], alternatives, pair_cost, original)
        notes.append("proven by exhaustion: " + ("a single column covers every row" if len(full) else
                                                  "no single column covers every row"))
        found = [sorted(original[s].tolist()) for s in solutions]
        return Cover(found[0], found[1:], greedy, True, float(len(found[0])), reduced.shape, notes)
    best, result = _solve(reduced, None, [], time_limit)
    if best is None:
        notes.append(f"HiGHS found no cover ({result.message}); the greedy cover stands")
        return Cover(greedy, [], greedy, False, 0.0, reduced.shape, notes)
    proven = result.status == 0 and getattr(result, "mip_gap", 1.0) <= 1e-9
    bound = float(getattr(result, "mip_dual_bound", np.nan))
    if not proven:
        notes.append(f"HiGHS stopped before proving the minimum ({result.message})")
        if len(greedy) <= len(best):
            best = None
    found = [best] if best is not None else []
    if best is not None and len(best) == 2:
        found += _other_pairs(reduced, best, alternatives, pair_cost, original)
    while best is not None and len(best) > 2 and len(found) <= alternatives:
        other, result = _solve(reduced, len(best), found, time_limit)
        if other is None:
            break
        found.append(other)
    if not found:
        return Cover(greedy, [], greedy, False, bound, reduced.shape, notes)
    solutions = [sorted(original[s].tolist()) for s in found]
    return Cover(solutions[0], solutions[1:], greedy, proven, bound, reduced.shape, notes)
