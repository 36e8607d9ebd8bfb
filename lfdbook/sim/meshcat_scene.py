"""A serverless meshcat exporter: MuJoCo model + recorded ``qpos`` -> one animated HTML page.

meshcat's own ``Visualizer`` starts a ZeroMQ/tornado server and asks it for the scene before it
can write a static page.  Here the scene commands are built and packed in-process, exactly in the
wire format the meshcat viewer understands (msgpack), and written into one HTML file together
with the viewer's JavaScript.  No port is opened and no URL is fetched: the page works offline,
inline in a notebook (as an ``<iframe srcdoc>``) and embedded in the book.

How a MuJoCo scene is mapped
----------------------------
Every visible geom becomes one meshcat object placed in world coordinates:

==============  ==============================================================
MuJoCo geom     meshcat object
==============  ==============================================================
plane           thin box (an infinite plane is drawn ``plane_extent`` wide)
sphere          ``Sphere``
ellipsoid       ``Ellipsoid``
box             ``Box`` (MuJoCo sizes are half extents)
capsule         triangle mesh (meshcat has no capsule primitive)
cylinder        triangle mesh (meshcat's cylinder points along y, MuJoCo's along z)
mesh            triangle mesh from ``model.mesh_vert`` / ``model.mesh_face``
==============  ==============================================================

Colours come from the geom's material when it has one, otherwise from ``geom_rgba``.  Geoms
whose pose changes along the trajectory get an animation track (position and quaternion per
frame); the others are placed once.
"""

from __future__ import annotations

import base64
import html
import importlib.resources
import warnings
from collections.abc import Iterable
from pathlib import Path as FsPath

import numpy as np

__all__ = [
    "MeshcatScene",
    "capsule_mesh",
    "cylinder_mesh",
    "scene_from_mujoco",
]

# MuJoCo's mjtGeom values (stable across 2.x-4.x); kept numeric so importing this module is cheap.
_GEOM_PLANE, _GEOM_HFIELD, _GEOM_SPHERE, _GEOM_CAPSULE = 0, 1, 2, 3
_GEOM_ELLIPSOID, _GEOM_CYLINDER, _GEOM_BOX, _GEOM_MESH = 4, 5, 6, 7


def capsule_mesh(radius: float, half_length: float, n_around: int = 24, n_cap: int = 6):
    """Triangle mesh of a capsule along z: a cylinder of ``2 * half_length`` with hemispheres.

    Returns ``(vertices (V, 3) float32, faces (F, 3) uint32)``; the surface is closed.
    """
    if radius <= 0 or half_length < 0:
        raise ValueError(
            f"capsule needs radius > 0 and half_length >= 0, got {radius}, {half_length}"
        )
    # Latitude rings from the top pole to the bottom pole; the two equator rings are offset by
    # +-half_length so the straight part appears between them.
    upper = np.linspace(0.0, np.pi / 2, n_cap + 1)[1:]  # polar angle from +z, excluding pole
    lower = np.pi - upper[::-1]
    polar = np.concatenate([upper, lower])
    z_offset = np.where(polar <= np.pi / 2, half_length, -half_length)
    return _lathe(radius * np.sin(polar), radius * np.cos(polar) + z_offset,
                  top=radius + half_length, bottom=-(radius + half_length), n_around=n_around)


def cylinder_mesh(radius: float, half_length: float, n_around: int = 32):
    """Triangle mesh of a closed cylinder along z (centre at the origin)."""
    if radius <= 0 or half_length <= 0:
        raise ValueError(
            f"cylinder needs radius > 0 and half_length > 0, got {radius}, {half_length}"
        )
    return _lathe(np.array([radius, radius]), np.array([half_length, -half_length]),
                  top=half_length, bottom=-half_length, n_around=n_around)


def _lathe(ring_r, ring_z, top, bottom, n_around):
    """Revolve rings (radius, z) around z and close them with a pole vertex at each end."""
    ring_r, ring_z = np.asarray(ring_r, float), np.asarray(ring_z, float)
    n_rings = len(ring_r)
    phi = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    ring_xyz = np.stack(
        [ring_r[:, None] * np.cos(phi), ring_r[:, None] * np.sin(phi),
         np.broadcast_to(ring_z[:, None], (n_rings, n_around))], axis=-1,
    ).reshape(-1, 3)
    vertices = np.vstack([[0.0, 0.0, top], ring_xyz, [0.0, 0.0, bottom]])
    top_i, bottom_i = 0, len(vertices) - 1
    j = np.arange(n_around)
    j_next = (j + 1) % n_around

    def ring(i):  # vertex indices of ring i
        return 1 + i * n_around

    faces = [np.stack([np.full(n_around, top_i), ring(0) + j, ring(0) + j_next], axis=1)]
    for i in range(n_rings - 1):
        a, b = ring(i) + j, ring(i) + j_next
        c, d = ring(i + 1) + j, ring(i + 1) + j_next
        faces += [np.stack([a, c, b], axis=1), np.stack([b, c, d], axis=1)]
    last = ring(n_rings - 1)
    faces.append(np.stack([np.full(n_around, bottom_i), last + j_next, last + j], axis=1))
    return vertices.astype(np.float32), np.vstack(faces).astype(np.uint32)


def _rgba_to_material(rgba):
    from meshcat.geometry import MeshPhongMaterial

    r, g, b, a = (float(np.clip(c, 0.0, 1.0)) for c in rgba)
    color = (int(round(r * 255)) << 16) | (int(round(g * 255)) << 8) | int(round(b * 255))
    return MeshPhongMaterial(color=color, opacity=a, transparent=a < 1.0)


def _quat_xyzw(mat):
    """Rotation matrices (..., 3, 3) -> unit quaternions (..., 4) in three.js order (x, y, z, w)."""
    m = np.asarray(mat, float)
    w = np.sqrt(np.maximum(0.0, 1.0 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2])) / 2
    x = np.sqrt(np.maximum(0.0, 1.0 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1.0 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1.0 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2])) / 2
    x = np.copysign(x, m[..., 2, 1] - m[..., 1, 2])
    y = np.copysign(y, m[..., 0, 2] - m[..., 2, 0])
    z = np.copysign(z, m[..., 1, 0] - m[..., 0, 1])
    q = np.stack([x, y, z, w], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _homogeneous(pos, mat):
    t = np.eye(4)
    t[:3, :3] = np.asarray(mat, float).reshape(3, 3)
    t[:3, 3] = pos
    return t


class MeshcatScene:
    """A meshcat scene assembled without a server.

    Build it with :func:`scene_from_mujoco` (or :meth:`add_object` / :meth:`set_animation`),
    then show it inline (the object has an HTML representation), :meth:`save` it as a page, or
    take :meth:`to_html` / :meth:`iframe` for embedding.

    Parameters
    ----------
    title
        Page title of the standalone HTML.
    """

    def __init__(self, title: str = "lfdbook scene"):
        self.title = title
        self._commands: list[dict] = []
        self.object_paths: list[str] = []
        self.n_frames = 0

    # -- building -------------------------------------------------------------------------
    def _path(self, name: str):
        from meshcat.path import Path

        parts = tuple(p for p in ("meshcat", *name.split("/")) if p)
        return Path(parts)

    def add_object(self, name: str, geometry, material, transform=None) -> None:
        """Add a meshcat ``geometry`` with ``material`` at ``name`` (``"robot/link1"``)."""
        from meshcat.commands import SetObject, SetTransform

        path = self._path(name)
        self._commands.append(SetObject(geometry, material, path).lower())
        if transform is not None:
            self._commands.append(SetTransform(np.asarray(transform, float), path).lower())
        self.object_paths.append(path.lower())

    def set_camera(self, position) -> None:
        """Place the default camera at ``position`` (z-up world coordinates).

        meshcat's orbit controls always look at the world origin, so centre the scene there.
        """
        from meshcat.commands import SetProperty
        from meshcat.path import Path

        x, y, z = (float(v) for v in np.asarray(position, float).reshape(3))
        # The camera sits in meshcat's y-up "rotated" frame: world (x, y, z) -> (x, z, -y).
        self._commands.append(SetProperty(
            "position", [x, z, -y], Path(("Cameras", "default", "rotated", "<object>"))).lower())

    def set_animation(self, tracks: dict[str, tuple[np.ndarray, np.ndarray]], fps: float,
                      loop: bool = True) -> None:
        """Animate objects: ``tracks[name] = (positions (F, 3), quaternions_xyzw (F, 4))``."""
        from meshcat.animation import AnimationClip, AnimationTrack
        from meshcat.commands import SetAnimation

        if not np.isfinite(fps) or fps <= 0:
            raise ValueError(f"fps must be a positive number, got {fps!r}")
        clips = {}
        n_frames = 0
        for name, (pos, quat) in tracks.items():
            pos, quat = np.asarray(pos, float), np.asarray(quat, float)
            if pos.ndim != 2 or pos.shape[1] != 3 or quat.shape != (len(pos), 4):
                raise ValueError(
                    f"track {name!r}: expected positions (F, 3) and quaternions (F, 4), "
                    f"got {pos.shape} and {quat.shape}"
                )
            frames = list(range(len(pos)))
            clip = AnimationClip(fps=fps)
            clip.tracks["position"] = AnimationTrack("position", "vector3", frames, pos.tolist())
            clip.tracks["quaternion"] = AnimationTrack(
                "quaternion", "quaternion", frames, quat.tolist()
            )
            clips[self._path(name)] = clip
            n_frames = max(n_frames, len(pos))

        class _Anim:  # the minimal object SetAnimation lowers
            def lower(self_inner):
                return [{"path": p.lower(), "clip": c.lower()} for p, c in clips.items()]

        # three.js treats a huge repetition count as "loop"; msgpack cannot carry Infinity safely.
        reps = 1_000_000 if loop else 1
        self._commands.append(SetAnimation(_Anim(), play=True, repetitions=reps).lower())
        self.n_frames = n_frames

    # -- output ---------------------------------------------------------------------------
    def command_bytes(self) -> list[bytes]:
        """The scene as meshcat wire messages (msgpack), in the order the viewer applies them."""
        import umsgpack

        return [umsgpack.packb(cmd) for cmd in self._commands]

    def to_html(self) -> str:
        """A self-contained HTML page: the meshcat viewer script plus the packed scene."""
        viewer_js = (
            importlib.resources.files("meshcat") / "viewer" / "dist" / "main.min.js"
        ).read_text(encoding="utf-8")
        payload = ",\n".join(
            '"' + base64.b64encode(b).decode("ascii") + '"' for b in self.command_bytes()
        )
        # Commands are decoded and applied synchronously, in order (meshcat's own static page
        # uses asynchronous fetch() calls whose completion order is not guaranteed).
        return _PAGE.format(
            title=html.escape(self.title), viewer_js=viewer_js, payload=payload
        )

    def save(self, path: str | FsPath) -> FsPath:
        """Write :meth:`to_html` to ``path`` and return the path."""
        path = FsPath(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.to_html(), encoding="utf-8")
        return path

    def iframe(self, height: int = 420) -> str:
        """An ``<iframe srcdoc=...>`` holding the whole page, for notebook output and the book."""
        srcdoc = html.escape(self.to_html(), quote=True)
        return (
            f'<iframe class="lfdbook-meshcat" title="{html.escape(self.title)}" '
            f'style="width:100%;height:{int(height)}px;border:1px solid #ddd" '
            f'srcdoc="{srcdoc}"></iframe>'
        )

    def _repr_html_(self) -> str:
        return self.iframe()


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
(function () {{
  var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
  var commands = [
{payload}
  ];
  commands.forEach(function (b64) {{
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    viewer.handle_command_bytearray(bytes);
  }});
  window.lfdbookSceneReady = true;
}})();
</script>
</body>
</html>
"""


def _check_qpos(model, qpos):
    if qpos is None:
        return np.asarray(model.qpos0, float)[None, :]
    q = np.asarray(qpos)
    if not np.issubdtype(q.dtype, np.number):
        raise TypeError(f"qpos must be a numeric array, got dtype {q.dtype}")
    q = q.astype(float)
    if q.ndim == 1:
        q = q[None, :]
    if q.ndim != 2 or q.shape[1] != model.nq:
        raise ValueError(
            f"qpos must have shape (n_frames, nq={model.nq}) or (nq,), got {np.shape(qpos)}"
        )
    if len(q) == 0:
        raise ValueError("qpos is empty: record at least one frame")
    if not np.all(np.isfinite(q)):
        raise ValueError("qpos contains NaN or infinite values")
    return q


def _geom_name(model, i):
    import mujoco

    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i)
    return (name or f"geom{i}").replace("/", "_")


def _geom_geometry(model, i, plane_extent):
    """meshcat geometry of geom ``i`` and a local offset transform (or None); None if skipped."""
    from meshcat import geometry as g

    gtype = int(model.geom_type[i])
    size = np.asarray(model.geom_size[i], float)
    if gtype == _GEOM_PLANE:
        sx, sy = (s if s > 0 else plane_extent / 2 for s in size[:2])
        offset = np.eye(4)
        offset[2, 3] = -0.001  # the box's top face lies in the plane
        return g.Box([2 * sx, 2 * sy, 0.002]), offset
    if gtype == _GEOM_SPHERE:
        return g.Sphere(size[0]), None
    if gtype == _GEOM_ELLIPSOID:
        return g.Ellipsoid(size[:3]), None
    if gtype == _GEOM_BOX:
        return g.Box(2 * size[:3]), None
    if gtype == _GEOM_CAPSULE:
        return g.TriangularMeshGeometry(*capsule_mesh(size[0], size[1])), None
    if gtype == _GEOM_CYLINDER:
        return g.TriangularMeshGeometry(*cylinder_mesh(size[0], size[1])), None
    if gtype == _GEOM_MESH:
        mesh_id = int(model.geom_dataid[i])
        v0, nv = int(model.mesh_vertadr[mesh_id]), int(model.mesh_vertnum[mesh_id])
        f0, nf = int(model.mesh_faceadr[mesh_id]), int(model.mesh_facenum[mesh_id])
        vertices = np.asarray(model.mesh_vert[v0 : v0 + nv], np.float32)
        faces = np.asarray(model.mesh_face[f0 : f0 + nf], np.uint32)
        return g.TriangularMeshGeometry(vertices, faces), None
    return None


def scene_from_mujoco(
    model,
    qpos=None,
    *,
    fps: float | None = None,
    geom_groups: Iterable[int] = (0, 1, 2),
    camera_position=(1.2, -1.2, 0.9),
    plane_extent: float = 2.0,
    title: str = "lfdbook scene",
    loop: bool = True,
) -> MeshcatScene:
    """Export a MuJoCo model and a recorded ``qpos`` trajectory as a :class:`MeshcatScene`.

    Parameters
    ----------
    model
        A ``mujoco.MjModel``.
    qpos
        ``(n_frames, nq)`` joint positions (or ``(nq,)`` for one pose; ``None`` uses ``qpos0``).
    fps
        Playback rate of the animation; defaults to ``1 / model.opt.timestep``.
    geom_groups
        Geom groups to draw (MuJoCo's viewer shows 0, 1 and 2 by default; collision-only geoms
        usually sit in group 3).
    camera_position
        Initial camera position in world (z-up) coordinates; it looks at the origin.
    plane_extent
        Width of the square drawn for an infinite plane.
    loop
        Replay the animation over and over instead of once.

    Returns
    -------
    MeshcatScene
        One object per visible geom, animated where its pose changes.
    """
    import mujoco

    if not isinstance(model, mujoco.MjModel):
        raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
    q = _check_qpos(model, qpos)
    fps = (1.0 / model.opt.timestep) if fps is None else float(fps)
    groups = set(int(gr) for gr in geom_groups)

    # Forward kinematics for every frame; only the geoms' world poses are needed.
    data = mujoco.MjData(model)
    n_frames = len(q)
    geom_pos = np.empty((n_frames, model.ngeom, 3))
    geom_mat = np.empty((n_frames, model.ngeom, 3, 3))
    for f in range(n_frames):
        data.qpos[:] = q[f]
        mujoco.mj_kinematics(model, data)
        geom_pos[f] = data.geom_xpos
        geom_mat[f] = data.geom_xmat.reshape(-1, 3, 3)

    scene = MeshcatScene(title=title)
    tracks = {}
    skipped = []
    for i in range(model.ngeom):
        if int(model.geom_group[i]) not in groups:
            continue
        mat_id = int(model.geom_matid[i])
        rgba = model.mat_rgba[mat_id] if mat_id >= 0 else model.geom_rgba[i]
        if rgba[3] <= 0:
            continue  # invisible geom
        made = _geom_geometry(model, i, plane_extent)
        if made is None:
            skipped.append(_geom_name(model, i))
            continue
        geometry, offset = made
        name = f"mujoco/{_geom_name(model, i)}"
        # A local offset (planes only) is baked into the per-frame pose.
        pose0 = _homogeneous(geom_pos[0, i], geom_mat[0, i])
        if offset is not None:
            pose0 = pose0 @ offset
        scene.add_object(name, geometry, _rgba_to_material(rgba), transform=pose0)
        moves = (np.ptp(geom_pos[:, i], axis=0).max() > 1e-9
                 or np.ptp(geom_mat[:, i].reshape(n_frames, 9), axis=0).max() > 1e-9)
        if moves:
            pos = geom_pos[:, i]
            if offset is not None:
                pos = pos + geom_mat[:, i] @ offset[:3, 3]
            tracks[name] = (pos, _quat_xyzw(geom_mat[:, i]))
    if skipped:
        warnings.warn(
            f"meshcat export skipped geoms of unsupported type (height fields, SDFs): {skipped}",
            stacklevel=2,
        )
    if not scene.object_paths:
        raise ValueError(f"no visible geoms in groups {sorted(groups)}: nothing to draw")
    scene.set_camera(camera_position)
    if tracks:
        scene.set_animation(tracks, fps=fps, loop=loop)
    scene.n_frames = n_frames
    return scene
