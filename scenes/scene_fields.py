"""Checked fields of a scene file's objects: numbers, matrices, and the error that names them.

Shared by the scene-file reader (`scenes.scene_file`) and the user-mesh
loader (`scenes.user_mesh`); ``fail(field, problem)`` is the caller's way to
say which object a problem belongs to.
"""

from __future__ import annotations

import numpy as np

from scenes.errors import UserError


class SceneFileError(UserError, ValueError):
    """A scene file that cannot be used; the message names the object and the field."""


def number(value, field: str, fail, positive: bool = False) -> float:
    """A finite number (and > 0 when ``positive``); JSON booleans and NaN do not count."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not np.isfinite(value) or (positive and not value > 0):
        kind = "a positive finite number" if positive else "a finite number"
        raise fail(field, f"must be {kind}, got {value!r}")
    return float(value)


def matrix(o: dict, key: str, shape, default, fail) -> np.ndarray:
    value = o.get(key, default)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise fail(key, f"must be numbers of shape {shape}") from None
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise fail(key, f"must be finite numbers of shape {shape}, got {arr.shape}")
    return arr
