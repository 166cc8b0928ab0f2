"""Directions on the unit sphere: tool directions, object orientations, and frames around them."""

from __future__ import annotations

import numpy as np

from ..choices import SAMPLINGS
from ..errors import InputError



def fibonacci_sphere(count: int) -> np.ndarray:
    """`count` nearly uniform unit vectors (the Fibonacci lattice): z_i = 1 - (2i+1)/N,
    longitude i * pi * (3 - sqrt 5); about 6.4 degrees apart at N = 1000."""
    i = np.arange(count, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / count
    longitude = i * np.pi * (3.0 - np.sqrt(5.0))
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    return np.stack([r * np.cos(longitude), r * np.sin(longitude), z], axis=1)


def random_sphere(count: int, seed: int = 0) -> np.ndarray:
    """`count` independent uniform unit vectors, reproducible from `seed`."""
    v = np.random.default_rng(seed).normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def sphere_directions(count: int, sampling: str = "uniform", seed: int = 0) -> np.ndarray:
    """`count` unit vectors on the sphere: a Fibonacci lattice (uniform) or seeded random
    points."""
    if count < 1:
        raise InputError(f"the number of directions must be at least 1, got {count}", None,
                         "give a count such as 500 or 1000")
    if sampling == "uniform":
        return fibonacci_sphere(count)
    if sampling == "random":
        return random_sphere(count, seed)
    raise InputError(f"unknown sampling '{sampling}'", None, "choose one of: " + ", ".join(SAMPLINGS.keys))


def spacing_degrees(count: int) -> float:
    """Typical angle between neighbours of `count` uniform directions (sqrt of the area per point)."""
    return float(np.degrees(np.sqrt(4.0 * np.pi / count)))


def perpendicular_frames(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors e1, e2 per axis such that (e1, e2, axis) is right-handed and orthonormal."""
    axes = np.asarray(axes, dtype=np.float64)
    helper = np.where(np.abs(axes[:, [0]]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    e1 = np.cross(axes, helper)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    return e1, np.cross(axes, e1)

