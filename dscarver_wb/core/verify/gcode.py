"""Reading back the programs FreeCAD's posts write: moves with their modal state.

Enough of RS274 for what DSCarver emits and checks: G0/G1 (modal), absolute X Y Z A B C and F,
comments in parentheses or after ';', line numbers, G17/G21/G54/G90-style words, M and T words
(the tool loaded by M6 is kept per move), G53 moves in machine coordinates (their values kept
apart: the program's frame does not say where they are), and LinuxCNC's switchable kinematics
(M428 on, M429 identity) per move.
Anything else (arcs, relative moves, inches) is refused: a program we cannot read back we cannot
check.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

AXES = ("X", "Y", "Z", "A", "B", "C")
WORD = re.compile(r"([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
# G53 moves are in machine coordinates, whose relation to the program's is the work offset on the
# machine: their axes read as +inf (a retract above everything, never a cut). G64 sets the path
# tolerance.
ACCEPTED_G = {0, 1, 17, 21, 40, 43, 49, 53, 54, 55, 56, 57, 58, 59, 64, 80, 90, 98, 99}


@dataclass(frozen=True)
class Program:
    """A program read back: per move its kind, end position (X Y Z A B C), feed and source line."""
    motion: np.ndarray      # (k,) 0 rapid, 1 feed, per move
    end: np.ndarray         # (k, 6) X Y Z A B C after each move (NaN: never set yet)
    feed: np.ndarray        # (k,) mm/min in force during each move
    line: np.ndarray        # (k,) source line number (1-based)
    tool: np.ndarray | None = None            # (k,) tool number loaded (M6) during each move, 0: none
    machine_target: np.ndarray | None = None  # (k, 3) the X Y Z a G53 move names (NaN elsewhere)
    kinematics: np.ndarray | None = None      # (k,) LinuxCNC's switchable kinematics in force:
                                              # 1 rotary on (M428), 0 identity (M429), -1 not set
    written: np.ndarray | None = None         # (k, 6) bool: the axes the move's own line names

    @property
    def count(self) -> int:
        return len(self.motion)

    def start(self, k: int) -> np.ndarray:
        return self.end[k - 1] if k > 0 else np.full(6, np.nan)

    def rotary_changes(self) -> np.ndarray:
        """(k,) bool: the move changes A, B or C."""
        before = np.vstack([np.full((1, 6), np.nan), self.end[:-1]])[:, 3:]
        after = self.end[:, 3:]
        changed = ~np.isclose(before, after, equal_nan=True, atol=1e-9)
        return changed.any(axis=1)

    def run_moves(self) -> list[tuple[int, int]]:
        """(first, stop) move indices of each maximal sequence of consecutive feed moves."""
        feed = np.concatenate([[False], self.motion == 1, [False]])
        edges = np.flatnonzero(np.diff(feed.astype(np.int8)))
        return list(zip(edges[::2].tolist(), edges[1::2].tolist()))

    def cutting_runs(self) -> list[np.ndarray]:
        """Each run of feed moves as (n, 3) tip positions (the start of its first move included)."""
        return [np.vstack([self.start(first)[:3], self.end[first:stop, :3]]) for first, stop in self.run_moves()]


def _strip(line: str) -> str:
    line = re.sub(r"\([^)]*\)", " ", line)
    return line.split(";", 1)[0].strip()


def parse(text: str) -> Program:
    """Read a program of G0/G1 moves (see the module doc); InputError with the line for anything
    else."""
    position = np.full(6, np.nan)
    motion_mode, feed = None, np.nan
    selected = loaded = 0
    switched = -1
    motion, ends, feeds, lines, tools, machine_targets, kinematics, writtens = [], [], [], [], [], [], [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = _strip(raw)
        if not line:
            continue
        words = WORD.findall(line)
        leftover = WORD.sub("", line).strip()
        if leftover:
            raise InputError(f"cannot read '{raw.strip()}'", f"line {number}", "give a program of G0/G1 moves")
        target = position.copy()
        moved = machine_frame = change = False
        given = np.zeros(6, dtype=bool)
        for letter, value in words:
            letter = letter.upper()
            v = float(value)
            if letter == "G":
                code = int(round(v))
                if v != code or code not in ACCEPTED_G:
                    raise InputError(f"G{value} is not supported here", f"line {number}",
                                     "only G0/G1 moves in absolute millimetres are checked")
                if code in (0, 1):
                    motion_mode = code
                machine_frame |= code == 53
            elif letter in AXES:
                target[AXES.index(letter)] = v
                given[AXES.index(letter)] = moved = True
            elif letter == "F":
                feed = v
            elif letter == "T":
                selected = int(round(v))
            elif letter == "M" and int(round(v)) == 6:
                change = True
            elif letter == "M" and int(round(v)) in (428, 429):
                switched = 1 if int(round(v)) == 428 else 0
            elif letter in "NMSHDPLOQR":
                continue
            else:
                raise InputError(f"the word {letter}{value} is not supported", f"line {number}",
                                 "only G0/G1 moves in absolute millimetres are checked")
        if change:
            loaded = selected
        named = np.full(3, np.nan)
        if moved and machine_frame:
            for letter, value in words:
                if letter.upper() in AXES:
                    k = AXES.index(letter.upper())
                    if k < 3:
                        named[k] = float(value)
                    target[k] = np.inf
        if moved:
            if motion_mode is None:
                raise InputError("a move before any G0 or G1", f"line {number}", "start moves with G0 or G1")
            motion.append(motion_mode)
            ends.append(target)
            feeds.append(feed)
            lines.append(number)
            tools.append(loaded if loaded else selected)
            machine_targets.append(named)
            kinematics.append(switched)
            writtens.append(given)
            position = target
    return Program(np.array(motion, dtype=np.int8), np.array(ends).reshape(-1, 6), np.array(feeds),
                   np.array(lines), np.array(tools, dtype=np.int64), np.array(machine_targets).reshape(-1, 3),
                   np.array(kinematics, dtype=np.int8), np.array(writtens, dtype=bool).reshape(-1, 6))
