"""RGB-D perception of the blocks on the table: depth -> point cloud -> segments -> PCA boxes.

A fixed camera looks straight down on the staging row. Its depth image is back-projected with
the camera's intrinsics (from its vertical field of view) into world points. Block points are
those standing above the table (and below the top of a lying block, which drops anything of
the arm that is in view); connected regions of such pixels are the blocks. PCA of a region's
points gives the block's long axis, the extents along the principal axes give the oriented
bounding box and its centre; the centre's height is half the measured top height, since a
staged block lies on the table. The block's length and width are the extents of its top face
alone, along that face's own principal axes: with the sides seen obliquely at a turned
block's rim, a 6 cm block measured up to 7 mm long, more than the 5 mm that tells two
lengths 1 cm apart; its top face alone gives every length in [0.06, 0.30] m within 3 mm
(blocks turned by up to 23 degrees and shifted by up to 2 cm). Nothing is read from the
simulator's ground truth.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import mujoco
import numpy as np

from bridgecraft.robot.scene import PERCEPTION_SIZE, visible_options

MIN_HEIGHT = 0.005  # m above the table: below this a point is table
MAX_HEIGHT = 0.08  # m: above this it is not a lying block (the arm, say)
MIN_PIXELS = 150  # smaller regions are noise or slivers
EDGE_MARGIN = 0.3  # fraction of a region's extent ignored at its rim when fitting the top face
TOP_FACE_BAND = 0.003  # m around the top face's height where points are on that face
PLANE_OUTLIER = 0.0005  # m off a first fitted plane where a seen point is not on the face


@dataclass(frozen=True)
class BlockEstimate:
    center: np.ndarray  # (3,) world
    axis: np.ndarray  # (3,) unit vector along the block's long side (horizontal)
    extents: np.ndarray  # (2,) length along the axis and width across it, of the top face
    pixels: int


class DepthCamera:
    def __init__(self, model: mujoco.MjModel, camera: str = "perception",
                 size: tuple[int, int] = PERCEPTION_SIZE):
        self.model = model
        self.camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        self.height, self.width = size
        self.renderer = mujoco.Renderer(model, self.height, self.width)
        self.options = visible_options()  # the camera sees the arm too
        fovy = np.radians(model.cam_fovy[self.camera])
        self.focal = self.height / (2 * np.tan(fovy / 2))  # pixels

    def capture(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """RGB image and depth (metres along the optical axis)."""
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.options)
        rgb = self.renderer.render().copy()
        self.renderer.enable_depth_rendering()
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.options)
        depth = self.renderer.render().copy()
        self.renderer.disable_depth_rendering()
        return rgb, depth

    def points(self, data: mujoco.MjData, depth: np.ndarray) -> np.ndarray:
        """(H, W, 3) world coordinates of every pixel."""
        rows, cols = np.indices(depth.shape)
        # Camera frame: x right, y up, looking along -z (MuJoCo's convention).
        x = (cols + 0.5 - self.width / 2) / self.focal * depth
        y = -(rows + 0.5 - self.height / 2) / self.focal * depth
        local = np.stack([x, y, -depth], axis=-1)
        rotation = data.cam_xmat[self.camera].reshape(3, 3)
        return local @ rotation.T + data.cam_xpos[self.camera]

    def close(self) -> None:
        self.renderer.close()


def label_regions(mask: np.ndarray) -> list[np.ndarray]:
    """4-connected regions of a boolean image, as arrays of (row, col)."""
    seen = np.zeros_like(mask, dtype=bool)
    regions = []
    height, width = mask.shape
    for start in zip(*np.nonzero(mask)):
        if seen[start]:
            continue
        seen[start] = True
        queue, members = deque([start]), []
        while queue:
            r, c = queue.popleft()
            members.append((r, c))
            for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if 0 <= nr < height and 0 <= nc < width and mask[nr, nc] and not seen[nr, nc]:
                    seen[nr, nc] = True
                    queue.append((nr, nc))
        regions.append(np.array(members))
    return regions


def fit_box(points: np.ndarray) -> BlockEstimate:
    """Oriented box of a block's points (N, 3) seen from above."""
    planar = points[:, :2]
    mean = planar.mean(axis=0)
    _, _, axes = np.linalg.svd(planar - mean, full_matrices=False)
    long_axis = axes[0]
    projected = (planar - mean) @ axes.T  # (N, 2) along the long and the short axis
    low, high = projected.min(axis=0), projected.max(axis=0)
    middle = mean + ((low + high) / 2) @ axes
    # The top face: points away from the rim, where the depth edge blurs into the sides.
    inner = np.all(np.abs(projected - (low + high) / 2) < (high - low) / 2 * (1 - EDGE_MARGIN),
                   axis=1)
    top = float(np.median(points[inner if inner.any() else slice(None), 2]))
    on_top = np.abs(points[:, 2] - top) < TOP_FACE_BAND
    return BlockEstimate(center=np.array([middle[0], middle[1], top / 2]),
                         axis=np.array([long_axis[0], long_axis[1], 0.0]),
                         extents=face_extents(planar[on_top] if on_top.sum() > 2 else planar),
                         pixels=len(points))


def face_extents(planar: np.ndarray) -> np.ndarray:
    """(length, width) of a face's (x, y) points along its own principal axes."""
    centred = planar - planar.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    projected = centred @ axes.T
    return projected.max(axis=0) - projected.min(axis=0)


def detect_blocks(camera: DepthCamera, data: mujoco.MjData,
                  region_low: np.ndarray, region_high: np.ndarray) -> list[BlockEstimate]:
    """Every block lying on the table inside the (x, y) rectangle [region_low, region_high]."""
    _, depth = camera.capture(data)
    points = camera.points(data, depth)
    heights = points[..., 2]
    inside = np.all((points[..., :2] >= region_low) & (points[..., :2] <= region_high), axis=-1)
    mask = inside & (heights > MIN_HEIGHT) & (heights < MAX_HEIGHT)
    estimates = []
    for region in label_regions(mask):
        if len(region) >= MIN_PIXELS:
            estimates.append(fit_box(points[region[:, 0], region[:, 1]]))
    return estimates


def seen_points(camera: DepthCamera, data: mujoco.MjData) -> np.ndarray:
    """(N, 3) world points of one capture: one look that several tests of the scene share
    (a 960 x 1280 capture costs about a third of a second here)."""
    _, depth = camera.capture(data)
    return camera.points(data, depth).reshape(-1, 3)


def deck_intervals(points: np.ndarray, low: float, high: float, half_depth: float,
                   gap_tolerance: float) -> list[tuple[float, float]]:
    """Extents in y of the block surfaces among `points` (`seen_points`) between heights
    `low` and `high` in the strip |x| < half_depth (the deck level of the bridge), merged
    across gaps < gap_tolerance."""
    keep = (points[:, 2] > low) & (points[:, 2] < high) & (np.abs(points[:, 0]) < half_depth)
    ys = np.sort(points[keep, 1])
    if len(ys) == 0:
        return []
    breaks = np.flatnonzero(np.diff(ys) > gap_tolerance)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(ys) - 1]])
    return [(float(ys[a]), float(ys[b])) for a, b in zip(starts, ends)]


def seen_above(points: np.ndarray, height: float, y_range: tuple[float, float],
               half_depth: float) -> bool:
    """Whether any of `points` (`seen_points`) is higher than `height` with y in `y_range`
    and |x| < half_depth: something a hand coming down there to that height would meet."""
    low, high = y_range
    return bool(np.any((points[:, 2] > height) & (points[:, 1] > low) & (points[:, 1] < high)
                       & (np.abs(points[:, 0]) < half_depth)))


def top_face_center(camera: DepthCamera, data: mujoco.MjData, height: float, band: float,
                    near: np.ndarray, radius: float) -> np.ndarray | None:
    """(x, y) centre of the top face seen at `height` (within `band`) inside the disc of
    `radius` around `near` (x, y), or None when nothing is seen there."""
    seen = top_face(camera, data, height, band, near, radius)
    return None if seen is None else seen[0]


def top_face(camera: DepthCamera, data: mujoco.MjData, height: float, band: float,
             near: np.ndarray, radius: float) -> tuple[np.ndarray, float] | None:
    """((x, y) centre, median height) of the top face seen within `band` of `height`
    inside the disc of `radius` around `near` (x, y), or None when nothing is seen there.

    The face is the connected patch of such pixels nearest to `near`: a cliff top at the
    same height inside the disc is another patch. Taken in, it moved a pillar's seen centre
    by 1.7 cm towards the cliff, and the slide that followed put a finger on the cliff top
    (traced on the policy's 0.168 m design)."""
    _, depth = camera.capture(data)
    points = camera.points(data, depth)
    mask = ((np.abs(points[..., 2] - height) < band)
            & (np.linalg.norm(points[..., :2] - near, axis=-1) < radius))
    if not mask.any():
        return None
    rows, cols = np.nonzero(mask)
    nearest = np.argmin(np.linalg.norm(points[rows, cols, :2] - near, axis=1))
    region = next(region for region in label_regions(mask)
                  if ((region[:, 0] == rows[nearest]) & (region[:, 1] == cols[nearest])).any())
    face = points[region[:, 0], region[:, 1]]
    low, high = face[:, :2].min(axis=0), face[:, :2].max(axis=0)
    return (low + high) / 2, float(np.median(face[:, 2]))


@dataclass(frozen=True)
class HeldTop:
    """The top face of a block held from above, seen beyond the fingers, along its modelled
    long axis from the modelled centre: where its ends are (None for a side the arm hides)
    and, where both ends are seen, the face's plane."""
    low: float | None  # m along the axis to the nearer end (negative)
    high: float | None  # m along the axis to the farther end
    normal: np.ndarray | None  # (3,) the top face's upward unit normal, world frame
    height: float | None  # m, the top face's height over the modelled centre


def held_top_face(camera: DepthCamera, data: mujoco.MjData, center: np.ndarray,
                  axis: np.ndarray, length: float, width: float, expected_top: float,
                  band: float, end_from: float, reach: float, min_points: int) -> HeldTop:
    """The top face (`HeldTop`) of a block held from above with `center` (x, y) and its long
    side along the horizontal unit `axis`, seen where it sticks out beyond the fingers: from
    `end_from` to `reach` past where its ends should be, within `width` / 2 across, within
    `band` of `expected_top`. A side with fewer than `min_points` seen is hidden. The plane
    is fitted over both sides, then again without the points more than `PLANE_OUTLIER` off
    it (pixels at the face's rim), and kept if `min_points` remain; from one side alone, of
    which the arm may hide half, the tilt would rest on a 1-2 cm stretch."""
    points = seen_points(camera, data)
    offset = points[:, :2] - center
    along = offset @ axis[:2]
    across = offset @ np.array([-axis[1], axis[0]])
    near = ((np.abs(along) > end_from) & (np.abs(along) < length / 2 + reach)
            & (np.abs(across) < width / 2) & (np.abs(points[:, 2] - expected_top) < band))
    low, high = near & (along < 0), near & (along > 0)
    seen_low, seen_high = low.sum() >= min_points, high.sum() >= min_points
    normal = height = None
    if seen_low and seen_high:
        design = np.stack([np.ones(near.sum()), along[near], across[near]], axis=1)
        heights = points[near, 2]
        plane, *_ = np.linalg.lstsq(design, heights, rcond=None)
        kept = np.abs(design @ plane - heights) < PLANE_OUTLIER
        if kept.sum() >= min_points:  # else no one plane: something besides the face
            plane, *_ = np.linalg.lstsq(design[kept], heights[kept], rcond=None)
            height, rise_along, rise_across = (float(v) for v in plane)
            across_axis = np.array([-axis[1], axis[0], 0.0])
            normal = (np.array([0.0, 0.0, 1.0]) - rise_along * np.array([axis[0], axis[1], 0.0])
                      - rise_across * across_axis)
            normal /= np.linalg.norm(normal)
    return HeldTop(float(along[low].min()) if seen_low else None,
                   float(along[high].max()) if seen_high else None, normal, height)


def held_top_height(camera: DepthCamera, data: mujoco.MjData, center: np.ndarray,
                    axis: np.ndarray, length: float, width: float,
                    expected_top: float, band: float, end_from: float,
                    min_points: int) -> float | None:
    """Height of the top face of a block held from above, seen where it sticks out beyond
    the fingers: between `end_from` and its end, along `axis`, either side of `center`
    (x, y), within `band` of `expected_top`. None if fewer than `min_points` are seen."""
    points = seen_points(camera, data)
    offset = points[:, :2] - center
    along = np.abs(offset @ axis[:2])
    across = np.abs(offset @ np.array([-axis[1], axis[0]]))
    keep = ((along > end_from) & (along < length / 2) & (across < width / 2)
            & (np.abs(points[:, 2] - expected_top) < band))
    if keep.sum() < min_points:
        return None
    return float(np.median(points[keep, 2]))
