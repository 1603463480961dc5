import numpy as np
import trimesh

from scenes.shapes import revolve
from scenes.uv import CAP_U, SIDE_U, box_uv, cylinder_uv


def test_a_revolved_mesh_wraps_without_a_smeared_seam():
    mesh = revolve(np.array([[0, 0], [0.03, 0], [0.03, 0.1], [0, 0.1]]))
    fuv = cylinder_uv(mesh.vertices, mesh.faces)
    corners = fuv.uv[fuv.face_uv]                                   # (F, 3, 2)
    normals = mesh.face_normals[:, 1]
    side = np.abs(normals) < 0.5
    spans = np.ptp(corners[side][..., 0], axis=1)
    assert spans.max() < 2 * SIDE_U / 40  # one facet of 48, never across the whole atlas
    assert np.all(corners[side][..., 0] >= 0) and np.all(corners[side][..., 0] < CAP_U)
    # The caps (faces along the axis) map into the cap cells; top above, bottom below.
    top, bottom = normals > 0.99, normals < -0.99
    assert top.any() and bottom.any()
    assert np.all(corners[top][..., 0] > CAP_U) and np.all(corners[top][..., 1] > 0.5)
    assert np.all(corners[bottom][..., 1] < 0.5)


def test_box_faces_map_to_their_own_cells():
    box = trimesh.creation.box(extents=[0.3, 0.02, 0.2])
    fuv = box_uv(box.vertices, box.faces)
    corners = fuv.uv[fuv.face_uv]
    cells = {(int(c[..., 0].mean() * 3), int(c[..., 1].mean() * 2)) for c in corners}
    assert len(cells) == 6
    for c in corners:  # each face stays inside one cell
        col, row = int(c[:, 0].mean() * 3), int(c[:, 1].mean() * 2)
        assert np.all((c[:, 0] * 3 >= col) & (c[:, 0] * 3 <= col + 1))
        assert np.all((c[:, 1] * 2 >= row) & (c[:, 1] * 2 <= row + 1))
