"""Serverless meshcat export vs meshcat's own server round trip, for the tour's arm scene.

meshcat's ``Visualizer`` starts a ZeroMQ server process; objects and the animation are sent to
it and ``static_html()`` asks it for the page.  ``lfdbook.sim.meshcat_scene`` packs the same
commands in-process.  Both produce a self-contained page; this script times both on the same scene.
"""

from __future__ import annotations

import time

import numpy as np


def _arm_rollout(n_frames: int):
    from lfdbook.sim import arm

    model = arm.planar_arm_model()
    s = np.linspace(0, 1, n_frames)
    path = np.stack([0.15 + 0.3 * s, 0.45 + 0.15 * np.sin(np.pi * s)], axis=1)
    qpos, _ = arm.track_joint_trajectory(model, arm.inverse_kinematics(path), control_dt=0.025)
    return model, qpos


def ours(model, qpos) -> str:
    from lfdbook.sim.meshcat_scene import scene_from_mujoco

    return scene_from_mujoco(model, qpos, fps=40).to_html()


def via_server(vis, scene) -> str:
    """Replay the same lowered commands through meshcat's server, then ask for the page."""
    import umsgpack

    for cmd in scene._commands:
        vis.window.zmq_socket.send_multipart(
            [cmd["type"].encode(), cmd["path"].encode(), umsgpack.packb(cmd)])
        vis.window.zmq_socket.recv()
    return vis.static_html()


def main(n_frames: int = 120, repeats: int = 5) -> None:
    import meshcat

    from lfdbook.sim.meshcat_scene import scene_from_mujoco

    model, qpos = _arm_rollout(n_frames)
    t0 = time.perf_counter()
    vis = meshcat.Visualizer()
    start_s = time.perf_counter() - t0
    scene = scene_from_mujoco(model, qpos, fps=40)

    def best(fn):
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        return min(times)

    t_ours = best(lambda: ours(model, qpos))
    t_server = best(lambda: via_server(vis, scene))
    print(f"scene: {len(scene.object_paths)} objects, {n_frames} frames")
    print(f"lfdbook serverless export (kinematics + packing + page): {1000 * t_ours:8.1f} ms")
    print(f"meshcat server round trip (packing done, send + page):   {1000 * t_server:8.1f} ms")
    print(f"meshcat server start-up (once per kernel):               {1000 * start_s:8.1f} ms")
    print(f"ratio server / serverless, per export:   {t_server / t_ours:5.2f}x")
    print(f"ratio incl. server start-up, first page: {(t_server + start_s) / t_ours:5.2f}x")
    if vis.window.server_proc is not None:
        vis.window.server_proc.kill()


if __name__ == "__main__":
    main()
