"""A seeded depth-sensor noise model (off by default).

Structured-light and stereo sensors (the RealSense of REAL275) show noise that
grows with the square of the distance, lose returns at depth edges, and
quantise disparity. This models those three effects, enough that a network
trained on rendered depth does not rely on perfect depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class DepthNoise:
    """Parameters of the depth noise."""

    sigma_m: float = 0.001
    """Noise floor (m, 1 sigma)."""
    sigma_per_m2: float = 0.002
    """Noise growth with the squared depth (m per m^2, 1 sigma)."""
    edge_dropout: float = 0.5
    """Probability a pixel on a depth edge loses its return."""
    edge_jump_m: float = 0.02
    """Depth jump between neighbours that makes an edge (m)."""
    quantum_m: float = 0.0005
    """Depth resolution (m)."""


def add_depth_noise(depth: np.ndarray, rng: np.random.Generator,
                    noise: DepthNoise = DepthNoise()) -> np.ndarray:
    """A noisy copy of ``depth`` (H, W) float32 metres; 0 stays "no return"."""
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got {depth.shape}")
    valid = depth > 0
    sigma = noise.sigma_m + noise.sigma_per_m2 * depth.astype(np.float64) ** 2
    noisy = depth + rng.standard_normal(depth.shape) * sigma
    if noise.quantum_m > 0:
        noisy = np.round(noisy / noise.quantum_m) * noise.quantum_m
    jump = ndimage.maximum_filter(depth, 3) - ndimage.minimum_filter(depth, 3)
    edges = valid & (jump > noise.edge_jump_m)
    dropped = edges & (rng.random(depth.shape) < noise.edge_dropout)
    return np.where(valid & ~dropped, noisy, 0.0).astype(np.float32)
