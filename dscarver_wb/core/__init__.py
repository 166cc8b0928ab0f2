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
    sample_models  built-in freeform parts for demos and offline tests

Nothing here imports FreeCAD.
"""
