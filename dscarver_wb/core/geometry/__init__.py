"""Stage 1, geometry: the part as a triangle mesh, read, checked and measured.

In: a mesh file (STL, OBJ, OFF, PLY) or arrays (V, F). Out: a valid `mesh.TriMesh` in millimetres,
its validation report (every problem with where and what to do), explicit repairs, curvature,
refinement, and the spatial queries later stages ask (Embree rays, nearest points, inside tests).

    mesh        the triangle-mesh type and its per-face/per-vertex geometry
    meshio      reading and writing STL, OBJ, OFF, PLY
    topology    edges, components, boundary loops, manifoldness, genus (OpenMesh half-edges)
    validation  checks with actionable messages, and explicit repairs
    inspection  the facts `dscarver inspect` reports (size, genus, curvature range, edges)
    remesh      refinement and isotropic remeshing to a target edge length (CGAL)
    curvature   principal curvatures and directions
    spatial     Embree rays, libigl nearest points and winding numbers
    cgal_bridge arrays to and from CGAL's polyhedra and soups
"""
