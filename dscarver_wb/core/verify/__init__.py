"""Stage 6, verification: what a path or a program really leaves on the part.

In: a `FinishingPath`, or G-code read back with its setup sheet, and the part. Out: measurements
(simulated residual, gouge, cutting runs, sharp turns, planner time) and the comparison of
patterns (the paper's Table 2).

    gcode        reading programs back (moves, rotary words, cutting runs)
    planner      machining time under acceleration and junction limits (as grbl's)
    measurement  residual, gouge, segments, sharp turns, time of a path or a program; comparison
"""
