"""Offscreen rendering of the scene to PNG, and of an episode to GIF or MP4.

`bridgecraft/__init__.py` sets MUJOCO_GL=egl when it is unset, before mujoco is imported,
so this works on a headless machine.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np

DEFAULT_SIZE = (480, 640)  # height, width
VIDEO_FPS = 2  # one frame per instruction reads best slowly
VIDEO_SUFFIXES = (".gif", ".mp4")
IMAGE_SUFFIXES = (".png",)


class SceneRenderer:
    """Renders frames of one model from its "side" camera."""

    def __init__(self, model: mujoco.MjModel, size: tuple[int, int] = DEFAULT_SIZE,
                 camera: str = "side"):
        self.renderer = mujoco.Renderer(model, height=size[0], width=size[1])
        self.camera = camera

    def frame(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.camera)
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def check_output_path(path: str | Path, suffixes: tuple[str, ...]) -> Path:
    """Fail before any work if the file could not be written."""
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        raise ValueError(f"{path}: the file must end in one of {', '.join(suffixes)}")
    if path.is_dir():
        raise ValueError(f"{path} is a directory, not a file path")
    parent = path.parent if str(path.parent) else Path(".")
    if parent.exists() and not parent.is_dir():
        raise ValueError(f"{path}: {parent} is not a directory")
    return path


def save_image(path: str | Path, frame: np.ndarray) -> Path:
    path = check_output_path(path, IMAGE_SUFFIXES)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, frame)
    return path


def save_video(path: str | Path, frames: list[np.ndarray], fps: int = VIDEO_FPS) -> Path:
    """GIF (looping) or MP4 (through imageio-ffmpeg), chosen by the suffix."""
    path = check_output_path(path, VIDEO_SUFFIXES)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, np.stack(frames), duration=1000 / fps, loop=0)
    else:
        iio.imwrite(path, np.stack(frames), fps=fps)
    return path
