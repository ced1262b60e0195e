"""Seeing a walk in 3-D: a Rerun recording of a `WalkResult`, and a replay through the exported
MJCF in MuJoCo (its viewer when there is a display, an offscreen MP4 when OpenGL is available,
the stick-figure MP4 of `harpy_rs.plots` otherwise).

    from harpy_rs import view
    view.to_rerun(result, "walk.rrd")       # open with `rerun walk.rrd` (extra: harpy-rs[view])
    view.mujoco_replay(result, "walk.mp4")  # needs mujoco (extra: harpy-rs[view])

Both read only what the walk recorded (the states, forces, capture point and feet), so a saved
result (`WalkResult.load`) replays without rerunning anything.
"""

from __future__ import annotations

import hashlib
import os
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from . import _core
from ._io import atomic_temporary
from ._optional import require
from .walk import WalkResult

__all__ = ["mujoco_replay", "to_rerun"]

#: Arrow length per newton of force in the recording (m/N): the robot's weight (≈ 48 N) draws as
#: a 0.24 m arrow.
FORCE_SCALE = 0.005


def _every(every: int) -> int:
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise _core.InvalidInputError(f"every: expected an integer >= 1, got {every!r}")
    return int(every)


def _quaternions_xyzw(rotations: np.ndarray) -> np.ndarray:
    from .export import rotation_to_quaternion

    q = rotation_to_quaternion(rotations)  # [w, x, y, z]
    return np.concatenate([q[:, 1:], q[:, :1]], axis=1)


def _ground_mesh(result: WalkResult, points: np.ndarray, margin: float = 1.0, n: int = 41) -> tuple[Any, Any]:
    """Vertices and triangles of the terrain under the walk's footprint (a grid of n × n)."""
    terrain = result.model.terrain
    lo, hi = points[:, :2].min(axis=0) - margin, points[:, :2].max(axis=0) + margin
    xs, ys = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
    vertices = np.array([[x, y, terrain.height(float(x), float(y))] for y in ys for x in xs])
    k = np.arange(n * n).reshape(n, n)[:-1, :-1].ravel()
    triangles = np.concatenate([np.stack([k, k + 1, k + n], 1), np.stack([k + 1, k + n + 1, k + n], 1)])
    return vertices, triangles


def to_rerun(result: WalkResult, path: str | os.PathLike[str], *, every: int = 10) -> Path:
    """Writes a Rerun recording (.rrd) of the walk, every `every`-th recorded tick on the
    timeline ``sim_time`` (s): the body as its box (``world/robot/body``), the legs as line
    strips from the body through pelvis, hip and knee to the foot (``world/robot/legs``), the
    feet, the whole-robot CoM, the capture point on the ground and the swing-foot target, the
    ground forces at the feet and the thrust at the thrusters as arrows (``FORCE_SCALE`` m/N),
    and the terrain under the walk as a mesh (static). Written atomically; returns the path."""
    rr = require("rerun", "view.to_rerun", "view")
    step = _every(every)
    if not isinstance(result, WalkResult):
        raise _core.InvalidInputError(f"result: expected a harpy_rs.WalkResult, got {type(result).__name__}")
    rows = np.arange(0, len(result.t), step)
    t = result.t[rows]
    xs = result.x[rows]
    pts = result.model.points(xs) if len(rows) else {}
    from .export import _BODY_HALF_SIZE

    with atomic_temporary(path, suffix=".rrd") as tmp:
        # one id per walk (its states' digest): two walks opened together stay two recordings
        digest = hashlib.sha256(np.ascontiguousarray(result.x).tobytes()).hexdigest()[:16]
        rec = rr.RecordingStream("harpy_rs", recording_id=f"harpy_rs-walk-{digest}")
        rec.save(str(tmp))
        if len(rows):
            every_point = np.concatenate([pts["body"], pts["foot_l"], pts["foot_r"]])
            vertices, triangles = _ground_mesh(result, every_point)
            rec.log("world/ground", rr.Mesh3D(vertex_positions=vertices, triangle_indices=triangles), static=True)
        quats = _quaternions_xyzw(xs[:, :9].reshape(-1, 3, 3)) if len(rows) else np.zeros((0, 4))
        for i, time in enumerate(t):
            rec.set_time("sim_time", duration=float(time))
            at = {k: v[i] for k, v in pts.items()}
            rec.log(
                "world/robot/body",
                rr.Boxes3D(centers=[at["body"]], half_sizes=[_BODY_HALF_SIZE], quaternions=[quats[i]]),
            )
            legs = [[at["body"], at[f"pelvis_{s}"], at[f"hip_{s}"], at[f"knee_{s}"], at[f"foot_{s}"]] for s in "lr"]
            rec.log("world/robot/legs", rr.LineStrips3D(legs))
            feet = result.feet[rows[i]]
            rec.log("world/robot/feet", rr.Points3D(feet, radii=0.01))
            rec.log("world/com", rr.Points3D([result.com_position[rows[i]]], radii=0.015))
            cp = result.capture_point[rows[i]]
            ground = result.model.terrain.height(float(cp[0]), float(cp[1]))
            rec.log("world/capture_point", rr.Points3D([[cp[0], cp[1], ground]], radii=0.015))
            rec.log("world/target", rr.Points3D([result.target[rows[i]]], radii=0.01))
            ug = result.u_ground[rows[i]].reshape(2, 3)
            rec.log("world/forces/ground", rr.Arrows3D(origins=feet, vectors=ug * FORCE_SCALE))
            ut = result.u_thrust[rows[i]].reshape(2, 3)
            thrusters = [at["thruster_l"], at["thruster_r"]]
            rec.log("world/forces/thrust", rr.Arrows3D(origins=thrusters, vectors=ut * FORCE_SCALE))
        rec.flush()
        rec.disconnect()
    return Path(path)


def _gl_available() -> bool:
    """Whether MuJoCo can make an offscreen OpenGL context here (EGL, OSMesa or GLFW)."""
    try:
        import mujoco

        model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        mujoco.Renderer(model, 8, 8).close()
        return True
    except Exception:  # no GL library, no display, no device: the caller falls back
        return False


def mujoco_replay(
    result: WalkResult,
    path: str | os.PathLike[str] | None = None,
    *,
    fps: int = 25,
    size: tuple[int, int] = (640, 480),
    viewer: bool | None = None,
) -> Path | None:
    """Replays the walk's recorded states in MuJoCo through the exported MJCF (the servo knee
    model; its qpos from `export.to_mujoco`, no simulation): in MuJoCo's passive viewer when
    `viewer` (default: when there is a display and no `path`), else rendered offscreen to an MP4
    at `path` (`fps`, `size` in pixels) when OpenGL is available, else the stick-figure MP4 of
    `harpy_rs.plots.walk_animation` at `path`. Returns the MP4's path (None for the viewer)."""
    if "mujoco" not in sys.modules and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen without a display (read at import)
    mujoco = require("mujoco", "view.mujoco_replay", "view")
    from . import export

    if not isinstance(result, WalkResult):
        raise _core.InvalidInputError(f"result: expected a harpy_rs.WalkResult, got {type(result).__name__}")
    if viewer is None:
        viewer = path is None and bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if not viewer and path is None:
        raise _core.InvalidInputError("path: expected an MP4 path (there is no display for the viewer)")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= 240:
        raise _core.InvalidInputError(f"fps: expected an integer in 1..=240, got {fps!r}")
    width, height = (int(v) for v in size)
    if not (16 <= width <= 4096 and 16 <= height <= 4096 and width % 2 == 0 and height % 2 == 0):
        raise _core.InvalidInputError(f"size: expected (width, height), even, in 16..=4096 pixels, got {size!r}")
    model = mujoco.MjModel.from_xml_string(export.mjcf_string(_core.Params.from_dict(result.params), knee="servo"))
    data = mujoco.MjData(model)
    qpos, _ = export.to_mujoco(result.x)
    dt = float(result.t[1] - result.t[0]) if len(result.t) > 1 else 1.0 / fps
    frames = np.arange(0, len(result.t), max(1, round(1.0 / (fps * dt))))
    if viewer:
        import time

        from mujoco import viewer as mj_viewer

        with mj_viewer.launch_passive(model, data) as v:
            for k in frames:
                data.qpos[:] = qpos[k]
                mujoco.mj_kinematics(model, data)
                v.sync()
                time.sleep(1.0 / fps)
        return None
    assert path is not None
    if not _gl_available():
        from . import plots

        warnings.warn(
            "view.mujoco_replay: MuJoCo has no OpenGL here (set MUJOCO_GL=egl or osmesa, or give it a display); "
            "wrote the stick-figure animation instead",
            RuntimeWarning,
            stacklevel=2,
        )
        plots.walk_animation(result, path, fps=fps)
        return Path(path)
    import imageio_ffmpeg

    renderer = mujoco.Renderer(model, height, width)
    camera = mujoco.MjvCamera()  # a free camera that looks at the body from the side and ahead
    camera.distance, camera.elevation, camera.azimuth = 1.6, -12.0, 120.0
    body = model.body("body").id
    try:
        with atomic_temporary(path, suffix=".mp4") as tmp:
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (width, height),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=2,  # yuv420p wants even sizes
                output_params=["-preset", "veryfast", "-f", "mp4"],  # the temporary's name has no .mp4
            )
            writer.send(None)
            try:
                for k in frames:
                    data.qpos[:] = qpos[k]
                    mujoco.mj_kinematics(model, data)
                    camera.lookat[:] = data.xpos[body] - [0.0, 0.0, 0.15]
                    renderer.update_scene(data, camera)
                    writer.send(np.ascontiguousarray(renderer.render()))
            finally:
                writer.close()
    finally:
        renderer.close()
    return Path(path)
