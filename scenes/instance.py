"""Category instances: watertight visual parts, primitive collision, mass, canonical frame.

An `ObjectInstance` is a deterministic function of (category, instance seed).
Everything is expressed in the object's canonical NOCS frame (docs/design.md): origin
at the centre of the tight axis-aligned box of the upright object, +y up.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from scenes.errors import UserError

if TYPE_CHECKING:
    # Imported where meshes are built: the perception API needs only the category
    # names from here, and importing trimesh costs it 0.5 s of its 2 s load budget.
    import trimesh

    from scenes.uv import FaceUV

CATEGORIES = ("bottle", "bowl", "camera", "can", "laptop", "mug")
"""The six NOCS categories, in NOCS order: the index is the category id. What each one is
(its generator, painter and traits) is its module's in `scenes.categories`."""
HANDLE_PART = "handle"
"""The name of a part whose visibility decides whether a view shows the object's handle
(a mug without it in view is symmetric about y)."""


@dataclass(frozen=True)
class CategorySpec:
    """One category: how its instances are made and painted, and what they are like."""

    name: str
    make: Callable[[int], ObjectInstance]
    """``instance seed -> ObjectInstance`` (untextured), deterministic."""
    paint: Callable[[ObjectInstance, np.random.Generator], list[Part]]
    """``(instance, rng) -> its parts with textures`` (`scenes.textures.dress`)."""
    symmetric: bool = False
    """Symmetric about its canonical y axis."""
    symmetric_without_handle: bool = False
    """Symmetric about y in a view that does not show its handle (`HANDLE_PART`)."""
    may_lie: bool = False
    """Spread scenes lay it on its side at times."""
    one_per_scene: bool = False
    """A scene holds one at most (an open laptop covers a quarter of the pick area)."""


class UnknownCategory(UserError, ValueError):
    """A category name outside `CATEGORIES`."""


def category_id(category: str) -> int:
    """NOCS id (0-5) of a category name."""
    check_category(category)
    return CATEGORIES.index(category)


def check_category(category: str) -> str:
    """``category`` itself, or `UnknownCategory` naming the six to choose from."""
    if category not in CATEGORIES:
        raise UnknownCategory(
            f"unknown category {category!r}; choose from {', '.join(CATEGORIES)}")
    return category


def parse_categories(text: str | None) -> tuple[str, ...] | None:
    """'mug,bowl' -> ('mug', 'bowl'), each checked; None or blank -> None (all six)."""
    if text is None or not text.strip():
        return None
    return tuple(check_category(c.strip()) for c in text.split(",") if c.strip())


@dataclass(frozen=True)
class Primitive:
    """One collision primitive in the canonical frame, with MuJoCo's size semantics."""

    kind: Literal["box", "cylinder", "capsule", "mesh"]
    size: tuple[float, ...]
    """box: half extents (3); cylinder and capsule: (radius, half length along local z);
    mesh: unused."""
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    """Orientation (w, x, y, z) of the primitive's local frame."""
    vertices: np.ndarray | None = field(default=None, compare=False)
    """mesh: (V, 3) vertices of a convex piece, in the primitive's frame."""


@dataclass(frozen=True)
class PartTexture:
    """An image mapped onto a part through per-face-corner UVs (`scenes.uv`)."""

    image: np.ndarray = field(compare=False)
    """(H, W, 3) uint8, row 0 at the top (v = 1)."""
    uv: FaceUV = field(compare=False)
    """Texture coordinates of the part's mesh faces."""


@dataclass(frozen=True)
class Part:
    """A named visual mesh (the mug's ``handle`` is one), watertight for procedural objects."""

    name: str
    mesh: trimesh.Trimesh
    rgba: tuple[float, float, float, float]
    """Flat colour: used where textures are off, and under a texture's missing texels."""
    texture: PartTexture | None = None
    """The part's texture, or None for the flat colour."""


@dataclass(frozen=True)
class ObjectInstance:
    """A procedural object, centred in its canonical frame."""

    category: str
    seed: int
    parts: tuple[Part, ...]
    collision: tuple[Primitive, ...]
    mass_kg: float
    friction: float
    shininess: float = 0.3
    """Material shininess in [0, 1] (inverse roughness)."""
    params: dict = field(default_factory=dict, compare=False)
    """The shape parameters drawn from the seed, for inspection."""
    mass_on_collision: bool = False
    """Mass from the collision pieces (a user mesh whose visual mesh is not watertight)."""

    @property
    def size(self) -> np.ndarray:
        """Metric extents (x, y, z) of the canonical bounding box (m)."""
        lo, hi = _bounds(self.parts)
        return hi - lo

    @property
    def scale(self) -> float:
        """NOCS scale: the diagonal of the bounding box (m)."""
        return float(np.linalg.norm(self.size))

    def mesh(self) -> trimesh.Trimesh:
        """All visual parts as one mesh (canonical frame)."""
        import trimesh

        return trimesh.util.concatenate([p.mesh for p in self.parts])

    def part(self, name: str) -> Part:
        return next(p for p in self.parts if p.name == name)


def _bounds(parts: tuple[Part, ...]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.min([p.mesh.bounds[0] for p in parts], axis=0)
    hi = np.max([p.mesh.bounds[1] for p in parts], axis=0)
    return lo, hi


def centred(category: str, seed: int, parts: list[Part], collision: list[Primitive],
            **kwargs) -> ObjectInstance:
    """Shifts parts and primitives so the bounding-box centre is the origin."""
    lo, hi = _bounds(tuple(parts))
    centre = (lo + hi) / 2.0
    moved_parts = []
    for p in parts:
        mesh = p.mesh.copy()
        mesh.apply_translation(-centre)
        moved_parts.append(Part(p.name, mesh, p.rgba, p.texture))
    moved_prims = [Primitive(c.kind, c.size, tuple(np.asarray(c.pos) - centre), c.quat,
                             c.vertices) for c in collision]
    return ObjectInstance(category, seed, tuple(moved_parts), tuple(moved_prims), **kwargs)


def instance_rng(category: str, seed: int) -> np.random.Generator:
    """The generator of one instance's shape parameters; distinct per category."""
    return np.random.default_rng([int(seed), category_id(category)])


def primitive_mesh(prim: Primitive) -> trimesh.Trimesh:
    """A collision primitive as a closed convex mesh in the instance's canonical frame."""
    import trimesh
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    w, x, y, z = prim.quat
    T[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
    T[:3, 3] = prim.pos
    if prim.kind == "mesh":
        return trimesh.convex.convex_hull(prim.vertices).apply_transform(T)
    if prim.kind == "box":
        return trimesh.creation.box(extents=2 * np.asarray(prim.size), transform=T)
    radius, half = prim.size[:2]
    if prim.kind == "cylinder":
        return trimesh.creation.cylinder(radius=radius, height=2 * half, sections=24,
                                         transform=T)
    return trimesh.creation.capsule(radius=radius, height=2 * half,
                                    count=[12, 12]).apply_transform(T)
