"""A user's own mesh as an object: textured visual parts, collision, mass.

``visual`` is any mesh file trimesh reads: STL, PLY, OBJ (with its MTL and
image textures), glTF / GLB (with their base-colour textures). A file of
several parts keeps them as separate visual parts, each with its own texture
or colour. What is simulated comes from a closed version of the whole:

- collision: the convex pieces the scene file gives (``collision``), or a
  CoACD decomposition of the visual parts (CoACD makes a manifold of an open
  or broken mesh first), cached by the file's content hash;
- mass: the visual mesh's volume when it is one closed mesh, else the
  collision pieces'.

Refused, naming the object and the file: meshes that make no solid (flat,
NaN vertices), textures that are missing or unreadable, an OBJ whose material
has a texture but whose faces have no UVs, a file that does not parse.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import trimesh

from scenes.instance import ObjectInstance, Part, PartTexture, Primitive, centred
from scenes.scene_fields import matrix, number
from scenes.uv import FaceUV

USER_MESH_SEED = -1
"""instance_seed recorded for a user mesh (it is not drawn from a seed)."""
TABLE_LIMIT_M = 0.6
"""Largest footprint extent of an object (m) that still fits the pick area."""
MAX_TEXTURE_PX = 2048
"""Textures larger than this on a side are scaled down (memory; the camera sees less)."""


def cache_dir() -> Path:
    """Where convex decompositions are cached (``$INKL_CACHE`` or the repo's ``.cache``)."""
    default = Path(__file__).resolve().parent.parent / ".cache"
    return Path(os.environ.get("INKL_CACHE", default)) / "coacd"


def user_mesh_instance(o: dict, category: str, base: Path, fail) -> ObjectInstance:
    """The `ObjectInstance` of a user mesh entry (validated field by field)."""
    R = matrix(o, "R", (3, 3), np.eye(3), fail)
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise fail("R", "is not a rotation (orthonormal, determinant +1)")
    t = matrix(o, "t", (3,), np.zeros(3), fail)
    scale = number(o.get("scale", 1.0), "scale", fail, positive=True)
    mass = number(o.get("mass_kg"), "mass_kg", fail, positive=True)
    friction = number(o.get("friction", 0.9), "friction", fail, positive=True)
    rgba = matrix(o, "rgba", (4,), (0.7, 0.7, 0.7, 1.0), fail)
    if np.any(rgba < 0) or np.any(rgba > 1):
        raise fail("rgba", f"must be 4 numbers in [0, 1], got {rgba.tolist()}")
    transform = np.eye(4)
    transform[:3, :3] = R * scale
    transform[:3, 3] = t
    visual_path = base / str(o["visual"])
    parts = load_visual_parts(visual_path, tuple(rgba), fail)
    for part in parts:
        part.mesh.apply_transform(transform)  # UVs follow the vertices
    # One mesh of all parts with the vertices that UV seams split merged again: what is
    # closed, and what CoACD decomposes (it crashed on a triangle soup).
    visual = trimesh.util.concatenate([p.mesh for p in parts])
    visual = trimesh.Trimesh(visual.vertices, visual.faces, process=True)
    _check_solid(visual, "visual", visual_path, fail)
    extent = visual.extents
    if max(extent[0], extent[2]) > TABLE_LIMIT_M or extent[1] > TABLE_LIMIT_M:
        raise fail("visual", f"the transformed mesh is {extent.round(3).tolist()} m, larger"
                   f" than the table's pick area ({TABLE_LIMIT_M} m); check 'scale' (mm files"
                   " need 0.001)")
    pieces = o.get("collision")
    if pieces is not None:
        if not isinstance(pieces, list) or not pieces:
            raise fail("collision", "must be a non-empty list of convex mesh files")
        hulls = []
        for k, rel in enumerate(pieces):
            piece = _load_mesh(base / str(rel), f"collision[{k}]", fail)
            piece.apply_transform(transform)
            hulls.append(_check_solid(piece, f"collision[{k}]", base / str(rel), fail))
    else:
        hulls = convex_pieces(visual, visual_path)
    # One closed mesh carries its own mass; parts or an open surface, the closed pieces.
    closed = len(parts) == 1 and visual.is_watertight and visual.volume > 0
    collision = [Primitive("mesh", (), (0.0, 0.0, 0.0), vertices=h.vertices) for h in hulls]
    return centred(category, USER_MESH_SEED, parts, collision, mass_kg=float(mass),
                   friction=float(friction), mass_on_collision=not closed,
                   params={"visual": str(visual_path)})


def load_visual_parts(path: Path, rgba: tuple, fail) -> list[Part]:
    """The visual parts of a mesh file, textured where the file says so (else ``rgba``)."""
    if not path.is_file():
        raise fail("visual", f"mesh file {path} not found")
    if path.suffix.lower() == ".obj":
        _check_obj_materials(path, fail)
    try:
        scene = trimesh.load(path, force="scene")
        meshes = [m for m in scene.dump(concatenate=False)
                  if isinstance(m, trimesh.Trimesh) and len(m.faces)]
    except Exception as err:  # trimesh raises many types for unreadable files
        raise fail("visual", f"cannot read {path} ({err})") from None
    if not meshes:
        raise fail("visual", f"cannot read {path}: it holds no triangle mesh")
    return [_part(f"part{k}" if len(meshes) > 1 else "body", m, rgba, path, fail)
            for k, m in enumerate(meshes)]


def _part(name: str, mesh: trimesh.Trimesh, rgba: tuple, path: Path, fail) -> Part:
    visual = mesh.visual
    image = None
    if isinstance(visual, trimesh.visual.TextureVisuals) and visual.material is not None:
        material = visual.material
        image = getattr(material, "image", None) or getattr(material, "baseColorTexture", None)
        if image is not None and (visual.uv is None or len(visual.uv) != len(mesh.vertices)):
            raise fail("visual", f"{path.name} has a texture but no UV coordinates for its"
                       " vertices; export it with UVs (OBJ 'vt' lines) or without the texture")
    bare = trimesh.Trimesh(mesh.vertices.copy(), mesh.faces.copy(), process=False)
    if image is None:
        return Part(name, bare, rgba)
    array = np.asarray(image.convert("RGB"))
    if max(array.shape[:2]) > MAX_TEXTURE_PX:
        import cv2

        f = MAX_TEXTURE_PX / max(array.shape[:2])
        array = cv2.resize(array, None, fx=f, fy=f, interpolation=cv2.INTER_AREA)
    # trimesh's UVs have v up from the image's bottom row, as `scenes.uv` does.
    uv = FaceUV(np.asarray(visual.uv, np.float64) % 1.0, mesh.faces.astype(np.int64))
    return Part(name, bare, rgba, PartTexture(array, uv))


def _check_obj_materials(path: Path, fail) -> None:
    """An OBJ's MTL files and their textures exist and read; a texture comes with UVs."""
    from PIL import Image

    text = path.read_text(errors="replace")
    has_uv = any(line.startswith("vt ") for line in text.splitlines())
    for line in text.splitlines():
        if not line.startswith("mtllib "):
            continue
        mtl = path.parent / line.split(maxsplit=1)[1].strip()
        if not mtl.is_file():
            raise fail("visual", f"{path.name} names material file {mtl.name}, which is"
                       " missing")
        for entry in mtl.read_text(errors="replace").splitlines():
            words = entry.split()
            if not words or words[0] not in ("map_Kd", "map_Ka"):
                continue
            texture = mtl.parent / words[-1]
            try:
                with Image.open(texture) as im:
                    im.verify()
            except (OSError, SyntaxError, ValueError) as err:
                raise fail("visual", f"texture {texture.name} of {mtl.name} cannot be read"
                           f" ({err.__class__.__name__}: {err})") from None
            if not has_uv:
                raise fail("visual", f"{path.name} has a texture ({texture.name}) but no UV"
                           " coordinates ('vt' lines); export it with UVs")


def _load_mesh(path: Path, field: str, fail) -> trimesh.Trimesh:
    if not path.is_file():
        raise fail(field, f"mesh file {path} not found")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types for unreadable files
        raise fail(field, f"cannot read {path} ({err})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise fail(field, f"cannot read {path}: it holds no triangle mesh")
    return mesh


MIN_SOLID_VOLUME_M3 = 1e-8
"""Convex hulls smaller than this (10 mm^3) are flat or degenerate: no solid to simulate."""


def _check_solid(mesh: trimesh.Trimesh, field: str, path: Path, fail) -> trimesh.Trimesh:
    """``mesh``'s convex hull, or a `SceneFileError` where no solid can be made of the mesh
    (NaN vertices, fewer than 4 points, all on a plane)."""
    if not np.all(np.isfinite(mesh.vertices)):
        raise fail(field, f"{path.name} holds NaN or infinite vertices")
    # A flat hull's volume divides by zero inside trimesh: the answer, not a warning to print.
    with np.errstate(divide="ignore", invalid="ignore"):
        try:
            hull = mesh.convex_hull
            volume = hull.volume
        except Exception:  # qhull raises its own error types on flat or tiny inputs
            hull, volume = None, 0.0
    if hull is None or len(hull.vertices) < 4 or not volume > MIN_SOLID_VOLUME_M3:
        raise fail(field, f"{path.name} is flat or degenerate ({len(mesh.vertices)} vertices):"
                   " no solid can be made of it; give a closed mesh with volume")
    return hull


def convex_pieces(mesh: trimesh.Trimesh, source: Path) -> list[trimesh.Trimesh]:
    """coacd convex decomposition of ``mesh``, cached by the source file's content hash
    and the transform (a mug took 11-83 s here: never per episode)."""
    key = hashlib.sha256(source.read_bytes() + np.round(mesh.vertices[:8], 6).tobytes())
    path = cache_dir() / f"{key.hexdigest()[:32]}.npz"
    if path.is_file():
        with np.load(path) as data:
            return [trimesh.Trimesh(data[f"v{k}"], data[f"f{k}"])
                    for k in range(int(data["n"]))]
    import coacd

    coacd.set_log_level("error")  # its progress log would flood the terminal
    # Close small holes first (an open box: 0.05 s); what stays open, CoACD's own manifold
    # preprocessing closes (20 s for the same box unrepaired).
    closed = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    if not closed.is_watertight:
        trimesh.repair.fill_holes(closed)
    parts = coacd.run_coacd(coacd.Mesh(closed.vertices, closed.faces), threshold=0.05,
                            max_convex_hull=16, preprocess_mode="auto")
    hulls = [trimesh.Trimesh(v, f).convex_hull for v, f in parts]
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"n": np.array(len(hulls))}
    for k, h in enumerate(hulls):
        arrays[f"v{k}"], arrays[f"f{k}"] = h.vertices, h.faces
    from scenes.files import atomic_write

    atomic_write(path, lambda p: np.savez(p, **arrays))
    return hulls
