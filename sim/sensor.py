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

import cv2
import numpy as np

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


def gaussian_noise(shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    """Standard normal float32 noise of ``shape``, seeded from ``rng``.

    OpenCV's generator, seeded from ``rng``: 3.7 ms for a 640x480x3 frame where numpy's
    takes 9.8 ms (its state is per thread, so a seed then a draw is reproducible).
    """
    cv2.setRNGSeed(int(rng.integers(1 << 31)))
    out = np.empty(shape, np.float32)
    cv2.randn(out, 0.0, 1.0)
    return out


def add_depth_noise(depth: np.ndarray, rng: np.random.Generator,
                    noise: DepthNoise = DepthNoise()) -> np.ndarray:
    """A noisy copy of ``depth`` (H, W) float32 metres; 0 stays "no return"."""
    if depth.ndim != 2:
        raise ValueError(f"depth must be (H, W), got {depth.shape}")
    valid = depth > 0
    depth = depth.astype(np.float32)
    # float32 draws and OpenCV's 3x3 max/min filters: 6 ms a 640x480 frame, not 18 ms.
    sigma = np.float32(noise.sigma_m) + np.float32(noise.sigma_per_m2) * depth * depth
    noisy = depth + gaussian_noise(depth.shape, rng) * sigma
    if noise.quantum_m > 0:
        q = np.float32(noise.quantum_m)
        noisy = np.round(noisy / q) * q
    kernel = np.ones((3, 3), np.uint8)
    jump = cv2.dilate(depth, kernel) - cv2.erode(depth, kernel)
    edges = valid & (jump > noise.edge_jump_m)
    dropped = edges & (rng.random(depth.shape, dtype=np.float32) < noise.edge_dropout)
    return np.where(valid & ~dropped, noisy, np.float32(0.0)).astype(np.float32)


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
        image = cv2.GaussianBlur(image, (0, 0), sigma)
    level = rng.uniform(*noise.noise_sigma)
    # Shot noise grows with the signal; a floor keeps the darks noisy too.
    std = level * np.sqrt(0.25 + image / 255.0)
    image = image + gaussian_noise(image.shape, rng) * std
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
