"""Stage 2, accessibility (the paper's section 4): which surface cells a real cutter reaches, and
from which object orientations.

In: a valid closed mesh (geometry), the cutter (ball, flutes, shank, holder) and the sampling
settings. Out: `accessibility.Accessibility`: blue-noise Voronoi cells, per cell its free tool
directions and the orientations that reach it, and the unreachable regions with their reasons.

    cutter         the ball-end cutter and its holder as coaxial bodies
    directions     tool directions and object orientations on the sphere
    cells          blue-noise surface samples and their intrinsic Voronoi cells
    accessibility  the probes, Embree collision rays and the cells x orientations product
"""
