"""The camera's sensor models: seeded depth noise and RGB exposure, colour, blur and noise.

Depth: structured-light and stereo sensors (the RealSense of REAL275) show
noise that grows with the square of the distance, lose returns at depth
edges, and quantise disparity. This models those three effects, enough that
a network trained on rendered depth does not rely on perfect depth.

RGB: every frame gets its own exposure (a gain) and white balance (a gain
per channel), a mild Gaussian blur (focus, motion) and shot-like noise, as a
consumer camera's auto-exposure and ISP leave them.

`SensorModel` applies both to a rendered frame; it is on wherever a user
perceives (`--no-depth-noise` turns both off).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

if TYPE_CHECKING:
    from sim.render import Frame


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


@dataclass(frozen=True)
class RgbNoise:
    """Parameters of the RGB sensor model; each frame draws its own values in these ranges."""

    exposure: tuple[float, float] = (0.75, 1.25)
    """Gain on all channels (auto-exposure)."""
    white_balance: float = 0.06
    """Largest relative gain difference of one channel from the others."""
    blur_sigma_px: tuple[float, float] = (0.0, 0.8)
    """Gaussian blur (px)."""
    noise_sigma: tuple[float, float] = (1.0, 4.0)
    """Per-pixel noise, in 8-bit levels (1 sigma), stronger in the darks' shot-noise sense."""


def add_rgb_noise(rgb: np.ndarray, rng: np.random.Generator,
                  noise: RgbNoise = RgbNoise()) -> np.ndarray:
    """A sensor-like copy of ``rgb`` (H, W, 3) uint8."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 (H, W, 3), got {rgb.dtype} {rgb.shape}")
    gain = rng.uniform(*noise.exposure) * (1 + rng.uniform(-1, 1, 3) * noise.white_balance)
    image = rgb.astype(np.float32) * gain.astype(np.float32)
    sigma = rng.uniform(*noise.blur_sigma_px)
    if sigma > 0.05:
        image = ndimage.gaussian_filter(image, (sigma, sigma, 0), truncate=2.5)
    level = rng.uniform(*noise.noise_sigma)
    # Shot noise grows with the signal; a floor keeps the darks noisy too.
    std = level * np.sqrt(0.25 + image / 255.0)
    image = image + rng.standard_normal(image.shape, dtype=np.float32) * std
    return np.clip(image + 0.5, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class SensorModel:
    """Both sensor models, applied to a rendered frame."""

    depth: DepthNoise = field(default_factory=DepthNoise)
    rgb: RgbNoise = field(default_factory=RgbNoise)

    def apply(self, frame: Frame, rng: np.random.Generator) -> Frame:
        """A copy of ``frame`` as the sensor would deliver it (instances and poses unchanged)."""
        return replace(frame, depth=add_depth_noise(frame.depth, rng, self.depth),
                       rgb=add_rgb_noise(frame.rgb, rng, self.rgb))
