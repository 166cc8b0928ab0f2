"""Pure geometry of DSCarver: numpy/scipy functions over (vertices, faces) arrays.

Pipeline order of the modules:
    errors      the one exception family every stage raises
    mesh        the triangle-mesh type and its per-face/per-vertex geometry
    meshio      reading and writing STL, OBJ, OFF, PLY
    topology    edges, components, boundary loops, manifoldness, genus (OpenMesh half-edges)
    validation  checks with actionable messages, and explicit repairs
    remesh      refinement and isotropic remeshing to a target edge length
    curvature   principal curvatures and directions
    cells       blue-noise surface samples and their intrinsic Voronoi cells
    cutter      the ball-end cutter and its holder as coaxial bodies
    directions  tool directions and object orientations on the sphere
    spatial     Embree rays, libigl nearest points and winding numbers
    accessibility  which cells the cutter reaches, from which orientations
    setcover    greedy and proven-minimum set covers (HiGHS)
    graphcut    alpha-expansion over the cell graph (PyMaxflow)
    heightfield height-field regions with the cutter's girth
    kinematics  setup frames and A/C positions of a 3+2 machine
    decomposition  the fewest setups and their machinable patches
    scallop     pass gap from the scallop target and curvature; simulated residual of a path
    heat        the iso-scallop distance field (nonhomogeneous heat method)
    isolines    its level loops (marching triangles)
    fermat      one connected Fermat spiral through the loops
    pathrefine  smoothing, attraction and repulsion of the path on the surface
    links       moves between passes that stay on the surface; retraction heights
    contourparallel  the conventional alternative: one pass per loop, linked inward
    zigzag      the other one: plane sections at a scallop-holding spacing, linked end to end
    cutterlocation  ball centres and tips, gouge- and collision-free
    finishing   the patch pipeline: refine, field, pattern, refinement, cutter locations
    gcode       reading programs back (moves, rotary words, cutting runs)
    planner     machining time under acceleration and junction limits (as grbl's)
    measurement residual, gouge, segments, sharp turns, time of a path or a program; comparison
    sample_models  built-in freeform parts for demos and offline tests

Nothing here imports FreeCAD.
"""
