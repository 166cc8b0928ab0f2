"""Stage 4, finishing (the paper's section 5): one patch, one tool axis, one path.

In: a patch surface (an open mesh), its tool axis, the cutter and `finishing.FinishSettings`.
Out: `finishing.FinishingPath`: cutter locations in cutting runs (one for the Fermat spiral),
checked against the whole part, with what could not be finished (unmachinable and lifted area).

    scallop          pass gap from the scallop target and curvature; the simulated residual
    heat             the iso-scallop distance field (nonhomogeneous heat method)
    isolines         its level loops (marching triangles)
    fermat           one connected Fermat spiral through the loops
    pathrefine       smoothing, attraction and repulsion of the path on the surface
    links            moves between passes that stay on the surface; retraction heights
    contourparallel  the conventional alternative: one pass per loop, linked inward
    zigzag           the other one: plane sections at a scallop-holding spacing
    cutterlocation   ball centres and tips, gouge- and collision-free
    finishing        the patch pipeline: refine, field, pattern, refinement, cutter locations
"""
