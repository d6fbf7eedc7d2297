"""Output files of the commands: checked before any work, written after it."""

from __future__ import annotations

from pathlib import Path

from bridgecraft.sim.render import IMAGE_SUFFIXES, VIDEO_SUFFIXES, check_output_path

BUILD_VIDEO_STRIDE, BUILD_VIDEO_FPS = 3, 10  # frames are captured every 0.1 s of sim time


def check_picture_paths(image: Path | None, video: Path | None) -> None:
    """Fail before any work if the image or video could not be written (ValueError)."""
    for path, suffixes in ((image, IMAGE_SUFFIXES), (video, VIDEO_SUFFIXES)):
        if path is not None:
            check_output_path(path, suffixes)


def save_design_pictures(outcome, image: Path | None, video: Path | None) -> None:
    """The final scene of a design episode, and one video frame per instruction."""
    from bridgecraft.sim.render import save_image, save_video

    if image:
        save_image(image, outcome.frames[-1])
    if video:
        save_video(video, outcome.frames)


def save_build_pictures(report, image: Path | None, video: Path | None) -> None:
    """The built bridge, and the construction at BUILD_VIDEO_FPS."""
    from bridgecraft.sim.render import save_image, save_video

    if image:
        save_image(image, report.frames[-1])
    if video:
        save_video(video, report.frames[::BUILD_VIDEO_STRIDE], fps=BUILD_VIDEO_FPS)
