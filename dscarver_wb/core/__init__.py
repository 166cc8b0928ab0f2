"""The geometry of DSCarver: plain functions over arrays (vertices V (n, 3) in mm, faces F (m, 3)),
in the libigl manner, with small result dataclasses. Nothing here imports FreeCAD.

The stages, in pipeline order (each package's docstring says what enters and leaves it):
    geometry   the part as a valid triangle mesh: reading, validation and repair, curvature
    access     which cells a real cutter reaches, from which object orientations (section 4)
    setups     the fewest fixture setups and their machinable patches (section 4)
    finish     one patch, one tool axis: the iso-scallop Fermat spiral and its rivals (section 5)
    program    a path as the moves an operation makes on the machine
    verify     what a path or a program leaves on the part and the stock: residual, gouge,
               turns, time, and the whole program set simulated on a tri-dexel stock
    samples    built-in parts for the demo and the offline tests
and beside them: errors (the one exception family), choices (every choice under all its names),
timing (stage timings).

Libraries, each for what it is made for: numpy and scipy (sparse matrices, HiGHS through
scipy.optimize.milp for the set covers), Embree (embreex) for the cutter's collision rays, libigl
for nearest points and winding numbers, OpenMesh for half-edge topology, CGAL for self-intersections
and remeshing, PyMaxflow for the graph cuts, CHOLMOD (scikit-sparse) for the heat method's solves,
numba for the stock simulation's kernels (interval removal along millions of dexel lines).
"""
