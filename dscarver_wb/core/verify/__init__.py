"""Stage 6, verification: what a path or a program really leaves on the part.

In: a `FinishingPath`, or G-code read back with its setup sheet, the part and a stock. Out:
measurements (simulated residual, gouge, cutting runs, sharp turns, planner time), the comparison
of patterns (the paper's Table 2), and the program set simulated on its stock, setup after setup.

    gcode        reading programs back (moves, rotary words, cutting runs)
    planner      machining time under acceleration and junction limits (as grbl's)
    measurement  residual, gouge, segments, sharp turns, time of a path or a program; comparison
    compiled     numba for the simulation's kernels, its cache where the user can write
    endmill      ball, flat and bull-nose end mills with shank and holder, as solids
    stock        the stock as a tri-dexel model: box, cylinder, grown part or mesh; removal, checks
    simulation   `dscarver verify`: every program on the stock, remaining material, gouges,
                 collisions, rapids through material, engagement, time
"""
