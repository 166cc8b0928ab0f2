"""The moves of one finishing operation, in its program frame (tool axis +Z, X Y Z the tool tip).

    up                           G53 G0 Z: the spindle to the machine's safe height (machine frame),
                                 before the table turns (or, without one, G0 Z ClearanceHeight)
    table                        G0 A C, when the program tilts the table
    over the entry               G0 X Y (and Z ClearanceHeight), then G0 Z SafeHeight
    first run                    G1 plunge to the entry at the vertical feed, the run at the
                                 horizontal feed
    each further run             G0 up to 2 mm above the height that clears the part along the
                                 traverse (at least SafeHeight, at most ClearanceHeight), G0
                                 across, G0 down to 2 mm above the run, G1 plunge, the run
    every rapid descent          ends where the ball is at least 2 mm from the part (the entry
                                 heights of core.finish.finishing), the plunge going on at feed
    leave                        G1 up to 2 mm above the last point (at least SafeHeight), then the
                                 G53 retract and the table back to A0 C0

The FreeCAD operation writes these moves as Path commands (in its machine's output mode, see
core.program.machine) and the time estimate plans the same moves, so what is timed is what is cut.
`tracked` gives every move with all of X, Y and Z, for outputs that need the whole point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

APPROACH_MM = 2.0       # how far above a run's entry the rapid descent stops
RAPID, PLUNGE, CUT = "rapid", "plunge", "cut"   # G0; G1 at the vertical feed; G1 at the horizontal


@dataclass(frozen=True)
class Move:
    """One straight move: its kind and the words it sets (X, Y, Z, A, C; None: unchanged)."""
    kind: str
    x: float | None = None
    y: float | None = None
    z: float | None = None
    a: float | None = None
    c: float | None = None

    def words(self) -> dict:
        return {k.upper(): v for k, v in (("x", self.x), ("y", self.y), ("z", self.z), ("a", self.a),
                                           ("c", self.c)) if v is not None}


def finishing_moves(runs, link_heights, clearance: float, safe: float, table=None,
                    approach: float = APPROACH_MM, over_entry: bool = False, entry_heights=None) -> list[Move]:
    """The moves of an operation cutting `runs` ((n, 3) tips, program frame) in order;
    `link_heights[k]` is the tip height that clears the part between runs k and k + 1;
    `table` = (A, C) degrees when the program positions the rotary axes. `over_entry`: the tool
    comes from a retract in the machine frame (G53, above everything), so the first move goes
    straight to ClearanceHeight over the entry, X, Y and Z at once (a controller with TCP needs
    all three); otherwise it rises to ClearanceHeight first and then crosses. `entry_heights[k]`,
    where given, is the lowest a rapid descent over run k's entry may end (the ball a stated
    margin from the part); the plunge at feed goes on from there. A retraction leaves the cut at
    the plunge feed for `approach` before it rises at rapid."""
    moves = [] if over_entry else [Move(RAPID, z=float(clearance))]
    if table is not None:
        moves.append(Move(RAPID, a=round(float(table[0]), 4), c=round(float(table[1]), 4)))
    for k, run in enumerate(runs):
        x0, y0, z0 = (float(v) for v in run[0])
        floor = float(entry_heights[k]) if entry_heights is not None else -np.inf
        if k == 0:
            first = [Move(RAPID, x=x0, y=y0, z=float(clearance))] if over_entry else [Move(RAPID, x=x0, y=y0)]
            moves += first + [Move(RAPID, z=min(float(clearance), max(float(safe), floor)))]
        else:
            traverse = min(clearance, max(safe, float(link_heights[k - 1]) + approach, floor))
            # Out of the cut at feed: material can stand over the end of a run (a crease the
            # ball was cut sideways into), which a rapid would go through.
            out = float(runs[k - 1][-1, 2]) + approach
            leave = [Move(PLUNGE, z=out)] if out < traverse else []
            moves += leave + [Move(RAPID, z=traverse), Move(RAPID, x=x0, y=y0),
                              Move(RAPID, z=min(traverse, max(z0 + approach, floor)))]
        moves.append(Move(PLUNGE, z=z0))
        moves += [Move(CUT, x=x, y=y, z=z) for x, y, z in np.asarray(run[1:], dtype=float).tolist()]
    moves.append(Move(PLUNGE, z=max(safe, float(runs[-1][-1, 2]) + approach)))
    return moves


def polyline(moves: list[Move], start=None) -> tuple[np.ndarray, list[str]]:
    """(points, kinds): the tip after each move that fixes X, Y and Z, and the kind of the move
    that reached it; moves before the position is known (from `start`, default unknown) are left
    out, as are rotary-only moves."""
    placed = [m for m in tracked(moves, start) if None not in (m.x, m.y, m.z)]
    points = np.array([(m.x, m.y, m.z) for m in placed], dtype=float).reshape(-1, 3)
    return points, [m.kind for m in placed]


def tracked(moves: list[Move], start=None) -> list[Move]:
    """The moves with X, Y and Z all written from the first move that fixes all three (or from
    the start, where `start` gives the tip there); the ones before it kept as they are."""
    position = [None, None, None] if start is None else [float(v) for v in start]
    out = []
    for move in moves:
        for i, value in enumerate((move.x, move.y, move.z)):
            if value is not None:
                position[i] = value
        moved = move.x is not None or move.y is not None or move.z is not None
        if moved and None not in position:
            out.append(Move(move.kind, *position, move.a, move.c))
        else:
            out.append(move)
    return out
