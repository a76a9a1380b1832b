"""The recorded walk as pictures of the robot: MuJoCo's offscreen renderer replays the bag.

The robot model is the MJCF of the MuJoCo TigerBug (``tigerbug.sim.mujoco_body.mjcf``, flat
ground); each frame puts the body where the bag says it was (``ground_truth/odom`` where
recorded, else the leg odometry ``odom``) and the joints at the nearest ``joint_states``, then
renders (``MUJOCO_GL=egl`` unless set). Writes ``filmstrip.png`` (``FRAMES`` stills with their
times) and ``walk.gif`` (the walk at ``GIF_FPS``, at most ``GIF_FRAMES`` frames). Where no OpenGL
context can be made, nothing is rendered and the reason is returned: the rest of the report is
written anyway.
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from .tables import pyplot, save_figure

FRAMES = 8
GIF_FPS = 4
GIF_FRAMES = 24
SIZE = (320, 240)


def _series(bag: Path):
    """(odom t, xyz, quat wxyz, source), (joint t, names, positions) from the bag."""
    from rosbags.highlevel import AnyReader
    truth, legs, joints = [], [], []
    names: list[str] = []
    with AnyReader([bag]) as reader:
        wanted = [c for c in reader.connections
                  if c.topic.endswith('odom') or c.topic.rsplit('/', 1)[-1] == 'joint_states']
        start = reader.start_time
        for conn, stamp, raw in reader.messages(connections=wanted):
            t = (stamp - start) * 1e-9
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic.rsplit('/', 1)[-1] == 'joint_states':
                if not names:
                    names = list(msg.name)
                if list(msg.name) == names:
                    joints.append((t, np.array(msg.position, dtype=float)))
                continue
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            row = (t, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z))
            (truth if conn.topic.endswith('ground_truth/odom') else legs).append(row)
    pose = truth or legs
    source = 'ground truth' if truth else 'leg odometry'
    return pose, source, names, joints


def render(bag: str | Path, outdir: Path) -> tuple[list[str], str | None]:
    """Write the filmstrip and the GIF into ``outdir``; returns (files written, None) or
    ([], why not)."""
    try:
        pose, source, names, joints = _series(Path(bag))
    except Exception as exc:  # noqa: BLE001 - a bag rosbags cannot read: said, the report goes on
        return [], f'cannot read the bag: {exc}'
    if not pose or not joints:
        return [], 'the bag has no ' + ' and no '.join(
            w for w, s in (('odom / ground_truth/odom', pose), ('joint_states', joints)) if not s)
    os.environ.setdefault('MUJOCO_GL', 'egl')
    try:
        import mujoco

        from ..sim.mujoco_body import MujocoParams, mjcf
        from ..sim.terrain import Terrain
        xml, _ = mjcf(MujocoParams(), Terrain())
        model = mujoco.MjModel.from_xml_string(xml)
        data = mujoco.MjData(model)
        renderer = mujoco.Renderer(model, SIZE[1], SIZE[0])
    except Exception as exc:  # noqa: BLE001 - no OpenGL (EGL) here, or no MuJoCo: say so
        return [], (f'no OpenGL for MuJoCo\'s offscreen renderer (MUJOCO_GL={os.environ.get("MUJOCO_GL")}): '
                    f'{type(exc).__name__}: {exc}')
    try:
        adr = {}
        for i, name in enumerate(names):
            try:
                adr[i] = model.joint(name).qposadr[0]
            except KeyError:
                continue
        pt = np.array([r[0] for r in pose])
        jt = np.array([r[0] for r in joints])
        t0, t1 = max(pt[0], jt[0]), min(pt[-1], jt[-1])
        if t1 <= t0:
            return [], 'odom and joint_states do not overlap in time'
        cam = mujoco.MjvCamera()
        cam.distance, cam.elevation, cam.azimuth = 0.75, -30.0, 135.0

        def frame(t: float) -> np.ndarray:
            i = min(int(np.searchsorted(pt, t)), len(pt) - 1)
            k = min(int(np.searchsorted(jt, t)), len(jt) - 1)
            data.qpos[:] = 0.0
            data.qpos[0:3] = pose[i][1]
            data.qpos[3:7] = pose[i][2]
            for j, a in adr.items():
                v = joints[k][1][j]
                data.qpos[a] = v if math.isfinite(v) else 0.0
            mujoco.mj_forward(model, data)
            cam.lookat[:] = [pose[i][1][0], pose[i][1][1], 0.05]
            renderer.update_scene(data, camera=cam)
            return renderer.render().copy()

        plt = pyplot()
        from matplotlib.animation import FuncAnimation, PillowWriter
        times = np.linspace(t0, t1, FRAMES)
        fig, axes = plt.subplots(2, FRAMES // 2, figsize=(FRAMES // 2 * 3.2, 2 * 2.6))
        for ax, t in zip(axes.ravel(), times):
            ax.imshow(frame(t))
            ax.set_title(f't = {t - t0:.1f} s', fontsize=9)
            ax.axis('off')
        fig.suptitle(f'The walk replayed (body pose: {source}; joints: joint_states)', fontsize=10)
        save_figure(fig, outdir / 'filmstrip.png', plt)
        n = int(min(GIF_FRAMES, max(2, (t1 - t0) * GIF_FPS)))
        gif_times = np.linspace(t0, t1, n)
        fig = plt.figure(figsize=(SIZE[0] / 100, SIZE[1] / 100), dpi=100)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.axis('off')
        im = ax.imshow(frame(gif_times[0]))
        anim = FuncAnimation(fig, lambda t: (im.set_data(frame(t)),), frames=gif_times, blit=False)
        anim.save(outdir / 'walk.gif', writer=PillowWriter(fps=GIF_FPS))
        plt.close(fig)
    finally:
        renderer.close()
    return ['filmstrip.png', 'walk.gif'], None


__all__ = ['render']
