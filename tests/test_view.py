"""3-D views of a walk: a Rerun recording (to a file, read back with Rerun's own tools) and a
MuJoCo replay (offscreen MP4; the stick-figure fallback without OpenGL)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import harpy_rs as hr
from harpy_rs import cli

rerun = pytest.importorskip("rerun", reason="the [view] extra (rerun-sdk)")
mujoco = pytest.importorskip("mujoco", reason="the [view] extra (mujoco)")
from harpy_rs import view  # noqa: E402

ENTITIES = ["body", "legs", "feet"]


@pytest.fixture(scope="module")
def walk() -> hr.WalkResult:
    return hr.simulate_walk(duration=1.0)


def _rows_per_entity(path: Path) -> dict[str, int]:
    out = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "print", str(path)], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    rows: dict[str, int] = {}
    for n, entity in re.findall(r"with (\d+) rows .* - (/\S+) - data columns", out.stdout):
        rows[entity] = rows.get(entity, 0) + int(n)
    return rows


def test_rerun_recording_has_every_entity_once_per_frame(walk: hr.WalkResult, tmp_path: Path) -> None:
    path = view.to_rerun(walk, tmp_path / "sub" / "walk.rrd", every=25)
    verified = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120
    )
    assert verified.returncode == 0, verified.stderr[-2000:]
    frames = len(range(0, len(walk.t), 25))
    rows = _rows_per_entity(path)
    per_frame = ["robot/body", "robot/legs", "robot/feet", "com", "capture_point", "target", "forces/ground"]
    for name in [*per_frame, "forces/thrust"]:
        assert rows[f"/world/{name}"] == frames, (name, rows)
    assert rows["/world/ground"] == 1  # static
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["walk.rrd"]  # no temporary left


def test_two_walks_are_two_recordings(walk: hr.WalkResult, tmp_path: Path) -> None:
    other = hr.simulate_walk(duration=1.0, speed=0.25)  # same length and status, another walk
    ids = []
    for r, name in [(walk, "a.rrd"), (other, "b.rrd"), (walk, "c.rrd")]:
        view.to_rerun(r, tmp_path / name, every=50)
        out = subprocess.run(
            [sys.executable, "-m", "rerun", "rrd", "print", str(tmp_path / name)], capture_output=True, text=True
        )
        ids.append(re.search(r'"(harpy_rs-walk-[0-9a-f]+)"', out.stdout).group(1))  # type: ignore[union-attr]
    assert ids[0] == ids[2] != ids[1]  # the same walk keeps its id


def test_rerun_arguments_are_checked(walk: hr.WalkResult, tmp_path: Path) -> None:
    for every in (0, 2.5, True):
        with pytest.raises(hr.InvalidInputError, match="every"):
            view.to_rerun(walk, tmp_path / "a.rrd", every=every)  # type: ignore[arg-type]
    with pytest.raises(hr.InvalidInputError, match="result"):
        view.to_rerun("walk.npz", tmp_path / "a.rrd")  # type: ignore[arg-type]


def _frames(path: Path) -> tuple[dict, list[np.ndarray]]:
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in reader]


def test_mujoco_replay_renders_the_walk_offscreen(walk: hr.WalkResult, tmp_path: Path) -> None:
    if not view._gl_available():
        pytest.skip("no OpenGL for MuJoCo here (EGL, OSMesa or a display)")
    path = view.mujoco_replay(walk, tmp_path / "replay.mp4", fps=20, size=(160, 120))
    meta, frames = _frames(path)
    assert meta["size"] == (160, 120) and meta["fps"] == 20 and len(frames) == 20  # 1 s at 20 fps
    assert all(f.std() > 5 for f in frames)  # the robot and the floor, not a blank image
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.5  # it moves


def test_without_opengl_the_replay_is_the_stick_figure_with_a_warning(
    walk: hr.WalkResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(view, "_gl_available", lambda: False)
    with pytest.warns(RuntimeWarning, match="stick-figure"):
        path = view.mujoco_replay(walk, tmp_path / "replay.mp4", fps=10)
    meta, frames = _frames(path)
    assert meta["fps"] == 10 and len(frames) == 10


def test_view_command_from_a_saved_walk(
    walk: hr.WalkResult, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    walk.save(tmp_path / "walk.npz")
    assert cli.main(["view", str(tmp_path / "walk.npz"), "--rerun", str(tmp_path / "w.rrd"), "--every", "50"]) == 0
    assert "rerun" in capsys.readouterr().out and (tmp_path / "w.rrd").stat().st_size > 0
    assert cli.main(["view", str(tmp_path / "walk.npz")]) == 2  # nothing asked
    assert cli.main(["view", str(tmp_path / "missing.npz"), "--rerun", str(tmp_path / "x.rrd")]) == 2
