import re

import numpy as np
import pytest
import umsgpack

from lfdbook.sim import arm
from lfdbook.sim.meshcat_scene import (
    MeshcatScene,
    _quat_xyzw,
    capsule_mesh,
    cylinder_mesh,
    scene_from_mujoco,
)

ALL_TYPES_XML = """
<mujoco>
  <compiler angle="radian"/>
  <asset>
    <material name="red" rgba="1 0 0 1"/>
    <mesh name="tet" vertex="0 0 0  1 0 0  0 1 0  0 0 1"/>
  </asset>
  <worldbody>
    <geom name="ground" type="plane" size="1 1 0.1"/>
    <geom name="still_box" type="box" size="0.1 0.2 0.3" pos="1 0 0" material="red"/>
    <geom name="ghost" type="sphere" size="0.1" rgba="1 1 1 0"/>
    <geom name="collision_only" type="sphere" size="0.1" group="3"/>
    <body name="b">
      <joint name="slide" type="slide" axis="1 0 0"/>
      <geom name="ball" type="sphere" size="0.05" rgba="0 1 0 1"/>
      <geom name="pill" type="capsule" size="0.02 0.1" pos="0 0 0.3"/>
      <geom name="can" type="cylinder" size="0.03 0.05" pos="0 0 0.6" rgba="0 0 1 0.5"/>
      <geom name="egg" type="ellipsoid" size="0.03 0.04 0.05" pos="0 0 0.8"/>
      <geom name="tetra" type="mesh" mesh="tet" pos="0 0 1"/>
    </body>
  </worldbody>
</mujoco>
"""


def _closed_and_outward(vertices, faces):
    v = vertices.astype(float)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    tri = v[faces]
    signed_volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    euler = len(v) - len(counts) + len(faces)
    return bool(np.all(counts == 2)), euler, signed_volume


@pytest.mark.parametrize("make,volume", [
    (lambda: capsule_mesh(0.1, 0.2, n_around=64, n_cap=16),
     np.pi * 0.1**2 * 0.4 + 4 / 3 * np.pi * 0.1**3),
    (lambda: cylinder_mesh(0.1, 0.2, n_around=128), np.pi * 0.1**2 * 0.4),
])
def test_generated_meshes_are_closed_outward_and_the_right_size(make, volume):
    vertices, faces = make()
    closed, euler, signed_volume = _closed_and_outward(vertices, faces)
    assert closed and euler == 2
    assert signed_volume == pytest.approx(volume, rel=0.02)  # positive: normals point out


def test_mesh_size_validation():
    with pytest.raises(ValueError, match="radius"):
        capsule_mesh(0.0, 0.1)
    with pytest.raises(ValueError, match="radius"):
        cylinder_mesh(0.1, 0.0)


def test_quaternion_of_a_quarter_turn_about_z():
    rz = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(_quat_xyzw(rz), [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)
    np.testing.assert_allclose(_quat_xyzw(np.eye(3)), [0, 0, 0, 1])


def _decoded(scene):
    return [umsgpack.unpackb(b) for b in scene.command_bytes()]


def test_every_geom_type_is_exported_with_colour_and_motion():
    import mujoco

    model = mujoco.MjModel.from_xml_string(ALL_TYPES_XML)
    qpos = np.linspace(0, 0.5, 20)[:, None]
    scene = scene_from_mujoco(model, qpos, fps=10)
    names = [p.rsplit("/", 1)[-1] for p in scene.object_paths]
    # invisible (alpha 0) and group-3 geoms are left out; everything else is drawn
    assert names == ["ground", "still_box", "ball", "pill", "can", "egg", "tetra"]
    cmds = _decoded(scene)
    objects = {c["path"].rsplit("/", 1)[-1]: c["object"] for c in cmds if c["type"] == "set_object"}
    kinds = {n: o["geometries"][0]["type"] for n, o in objects.items()}
    assert kinds == {"ground": "BoxGeometry", "still_box": "BoxGeometry",
                     "ball": "SphereGeometry", "pill": "BufferGeometry", "can": "BufferGeometry",
                     "egg": "SphereGeometry", "tetra": "BufferGeometry"}
    assert objects["still_box"]["materials"][0]["color"] == 0xFF0000  # from the material
    assert objects["ball"]["materials"][0]["color"] == 0x00FF00  # from geom rgba
    assert objects["can"]["materials"][0]["transparent"] is True
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    animated = sorted(a["path"].rsplit("/", 1)[-1] for a in anim["animations"])
    assert animated == ["ball", "can", "egg", "pill", "tetra"]  # the static ones are placed once
    ball = next(a for a in anim["animations"] if a["path"].endswith("/ball"))
    pos_track = next(t for t in ball["clip"]["tracks"] if t["name"] == ".position")
    assert len(pos_track["keys"]) == 20 and ball["clip"]["fps"] == 10
    np.testing.assert_allclose([k["value"][0] for k in pos_track["keys"]], qpos[:, 0])
    assert scene.n_frames == 20


def test_mesh_vertices_come_from_the_model():
    import mujoco

    model = mujoco.MjModel.from_xml_string(ALL_TYPES_XML)
    scene = scene_from_mujoco(model)
    (tetra,) = [c["object"] for c in _decoded(scene)
                if c["type"] == "set_object" and c["path"].endswith("/tetra")]
    data = tetra["geometries"][0]["data"]
    packed = data["attributes"]["position"]["array"]  # msgpack extension: float32 x, y, z, ...
    vertices = np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(vertices, model.mesh_vert[: model.mesh_vertnum[0]], rtol=1e-6)


def test_page_is_self_contained_and_iframe_embeds_it():
    model = arm.planar_arm_model()
    scene = scene_from_mujoco(model, np.zeros((3, model.nq)))
    page = scene.to_html()
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=", page)
    assert "fetch(" not in page.split("var commands")[1]  # commands are applied synchronously
    frame = scene.iframe(height=300)
    assert frame.startswith('<iframe class="lfdbook-meshcat"') and "height:300px" in frame
    assert "&lt;!DOCTYPE html&gt;" in frame
    assert scene._repr_html_().startswith("<iframe")


def test_save_writes_the_page(tmp_path):
    model = arm.planar_arm_model()
    path = scene_from_mujoco(model).save(tmp_path / "sub" / "scene.html")
    assert path.read_text().startswith("<!DOCTYPE html>")


@pytest.mark.parametrize("qpos,exc,match", [
    (np.zeros((5, 3)), ValueError, r"shape \(n_frames, nq=2\)"),
    (np.zeros((0, 2)), ValueError, "empty"),
    (np.array([[0.0, np.nan]]), ValueError, "NaN"),
    (np.array([["a", "b"]]), TypeError, "numeric"),
])
def test_bad_qpos(qpos, exc, match):
    with pytest.raises(exc, match=match):
        scene_from_mujoco(arm.planar_arm_model(), qpos)


def test_bad_model_and_fps():
    with pytest.raises(TypeError, match="mujoco.MjModel"):
        scene_from_mujoco("arm.xml")
    model = arm.planar_arm_model()
    with pytest.raises(ValueError, match="fps"):
        scene_from_mujoco(model, np.zeros((3, 2)) + [[0.0], [0.1], [0.2]], fps=0)


def test_track_shape_validation():
    with pytest.raises(ValueError, match="track 'x'"):
        MeshcatScene().set_animation({"x": (np.zeros((3, 3)), np.zeros((2, 4)))}, fps=10)
