"""Is the speaker visible in the final image? A per-frame measure, and the range at which a water
still lets a robot of a given colour stand out (the listener's distance cap).

The measure (docs/rendering.md says why this one): the RMS colour distance, in 8-bit sRGB
levels, of the robot's visible pixels from the mean colour of a thin ring of pixels around
them, with the sensor noise's variance (measured in the ring) taken out; and the share of the
robot's silhouette in the frame that no scenery hides. The ring is what the robot has to stand
out against (open water, floor, an occluding rock); a robot of bright and dark parts counts as
seen although their average may match the water. A frame shows the robot when the contrast is
at least ``CONTRAST_MIN_LEVELS``, at least a quarter of the silhouette is unoccluded and at least
``MIN_VISIBLE_PX`` pixels of it are seen.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import mujoco
import numpy as np

from aqua_sim.render.optics import PinholeCamera, linear_to_srgb

CONTRAST_MIN_LEVELS = 8.0  # 8-bit levels: below this a robot is a faint smudge at best
VISIBLE_SHARE_MIN = 0.25  # a quarter of the silhouette in frame not hidden (surfacing, kelp)
MIN_VISIBLE_PX = 4
_RING_FRACTION = 0.015  # ring width, as a fraction of the shorter image side (>= 2 px)
_RING_GAP_PX = 1  # skipped next to the robot: edge pixels mix robot and surround


@dataclasses.dataclass(frozen=True)
class FrameVisibility:
    contrast_levels: float  # NaN when no robot pixel is visible
    visible_share: float  # seen robot pixels / (seen + those hidden by scenery), in frame
    visible_px: int

    @property
    def visible(self) -> bool:
        return bool(
            self.visible_px >= MIN_VISIBLE_PX
            and self.visible_share >= VISIBLE_SHARE_MIN
            and self.contrast_levels >= CONTRAST_MIN_LEVELS
        )


class RobotSilhouette:
    """The robot's silhouette and visible pixels, rasterised on the CPU from its geometry.

    The hull, the dome and the flipper plates are convex (near enough), so each one's image is
    the convex hull of its projected vertices (thinned) or box corners; the leg stubs are left
    out. A silhouette pixel is visible when the rendered depth there lies within the robot's
    own depth range: scenery in front is nearer, what is seen past the robot is farther. This
    costs a fraction of a second GL pass over the robot's meshes (on a software renderer their
    triangles are most of such a pass); the ``mask`` layer still comes from that exact pass,
    and tests compare the two.
    """

    def __init__(self, model: mujoco.MjModel, geom_ids, camera: PinholeCamera):
        self.camera = camera
        self.ring_px = ring_width_px(camera.width, camera.height)
        by_count: dict[int, list] = {}  # parts with as many points go through numpy together
        for g in geom_ids:
            if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
                continue  # the leg stubs: 2 cm cylinders between hull and hips
            mesh = model.geom_dataid[g]
            adr, num = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            vert = model.mesh_vert[adr : adr + num].astype(float)
            lo, hi = vert.min(axis=0), vert.max(axis=0)
            if (hi - lo).min() < 0.05 * (hi - lo).max():  # a flat plate: its box corners
                signs = np.array(np.meshgrid(*[(0, 1)] * 3)).reshape(3, -1).T
                vert = lo + signs * (hi - lo)
            else:
                vert = vert[:: max(1, num // 300)]
            by_count.setdefault(len(vert), []).append((int(g), vert))
        #: (geom ids (k,), points (k, n, 3) in those geoms' frames), one entry per point count
        self.groups = [
            (np.array([g for g, _ in parts]), np.stack([v for _, v in parts]))
            for parts in by_count.values()
        ]

    def robot_pixels(self, data: mujoco.MjData, cam_pos, cam_rot, depth: np.ndarray):
        """The robot's crop (rows, cols slices, with room for the ring) and, in it, the pixels
        where it is seen and where scenery hides it; None when it is not (wholly) in front of
        the camera or not in frame. ``depth``: the GL pass's, m along the optical axis."""
        h, w = depth.shape
        f = self.camera.focal_px
        groups, zs = [], []
        for geoms, pts in self.groups:
            # Geom frames -> camera frame in one product; the camera looks along its -z.
            rot = np.swapaxes(data.geom_xmat[geoms].reshape(-1, 3, 3), 1, 2) @ cam_rot
            cam = pts @ rot + ((data.geom_xpos[geoms] - cam_pos) @ cam_rot)[:, None, :]
            z = -cam[..., 2]
            zs.append(z.ravel())
            with np.errstate(divide="ignore", invalid="ignore"):
                groups.append(
                    np.stack([0.5 * w + f * cam[..., 0] / z, 0.5 * h - f * cam[..., 1] / z], -1)
                )
        z = np.concatenate(zs)
        near, far = z.min(), z.max()
        if near <= 0.05:  # part of the robot at or behind the camera
            return None
        flat = np.concatenate([g.reshape(-1, 2) for g in groups])
        lo, hi = np.floor(flat.min(axis=0)).astype(int), np.ceil(flat.max(axis=0)).astype(int)
        uvs = [uv for g in groups for uv in g]
        pad = self.ring_px + _RING_GAP_PX + 1
        c0, r0 = max(lo[0] - pad, 0), max(lo[1] - pad, 0)
        c1, r1 = min(hi[0] + pad, w), min(hi[1] + pad, h)
        if c1 <= c0 or r1 <= r0:
            return None
        silhouette = np.zeros((r1 - r0, c1 - c0), np.uint8)
        for uv in uvs:  # OpenCV puts pixel centres at integer coordinates; 4 sub-pixel bits
            fixed = np.round((uv - (c0 + 0.5, r0 + 0.5)) * 16).astype(np.int32)
            cv2.fillConvexPoly(silhouette, cv2.convexHull(fixed), 1, cv2.LINE_8, shift=4)
        inside = silhouette.view(bool)
        d = depth[r0:r1, c0:c1]
        seen = inside & (d >= near - 0.02) & (d <= far * 1.01 + 0.02)
        hidden = inside & (d < near - 0.02)  # scenery in front of the robot
        return (slice(r0, r1), slice(c0, c1)), seen, hidden

    def measure(
        self, data: mujoco.MjData, cam_pos, cam_rot, depth: np.ndarray, image: np.ndarray
    ) -> FrameVisibility:
        """The robot's visibility in ``image`` (the final frame), with the GL pass's depth and
        the camera pose; all work is on the robot's crop."""
        pixels = self.robot_pixels(data, cam_pos, cam_rot, depth)
        if pixels is None:
            return FrameVisibility(math.nan, 0.0, 0)
        crop, seen, hidden = pixels
        return _contrast(image[crop], seen, hidden, self.ring_px)


def ring_width_px(width: int, height: int) -> int:
    return max(2, round(_RING_FRACTION * min(width, height)))


def _contrast(crop: np.ndarray, seen: np.ndarray, hidden: np.ndarray, ring_px: int):
    """How far the robot's visible pixels stand from the colour of a ring around them, in a
    crop with room for the ring; silhouette pixels that show what lies past the robot (its
    outline is convex, the robot not quite) count neither as seen nor as hidden."""
    n_seen = int(np.count_nonzero(seen))
    if n_seen == 0:
        return FrameVisibility(math.nan, 0.0, 0)
    share = n_seen / (n_seen + int(np.count_nonzero(hidden)))
    seen_u8 = seen.view(np.uint8)
    near = cv2.dilate(seen_u8, np.ones((2 * _RING_GAP_PX + 1,) * 2, np.uint8))
    outer = cv2.dilate(seen_u8, np.ones((2 * (_RING_GAP_PX + ring_px) + 1,) * 2, np.uint8))
    ring = outer > near
    if not ring.any():  # the robot fills the frame
        return FrameVisibility(math.inf, share, n_seen)
    image = crop.astype(np.float32)
    surround = image[ring].mean(axis=0)
    # RMS colour distance of the robot's pixels from the surround's mean colour, less the
    # sensor noise's variance: a robot of bright and dark parts counts, not their average.
    # The noise is measured in the ring from pixels two apart (past the blur's reach), half
    # their squared difference, so that a smooth gradient in the water does not count.
    robot = np.square(image[seen] - surround).sum(axis=1).mean()
    pairs = ring[:, 2:] & ring[:, :-2]
    noise = 0.0
    if pairs.any():
        noise = 0.5 * np.square(image[:, 2:][pairs] - image[:, :-2][pairs]).sum(axis=1).mean()
    return FrameVisibility(float(math.sqrt(max(robot - noise, 0.0))), share, n_seen)


def predicted_contrast_levels(
    distance_m: float,
    robot_linear: np.ndarray,
    beta_d_per_m: np.ndarray,
    beta_b_per_m: np.ndarray,
    b_inf_linear: np.ndarray,
) -> float:
    """Colour distance (8-bit levels) between a robot of linear radiance ``robot_linear`` seen at
    ``distance_m`` and the open water around it, by the revised image formation model."""
    t_d = np.exp(-np.asarray(beta_d_per_m) * distance_m)
    t_b = np.exp(-np.asarray(beta_b_per_m) * distance_m)
    robot = np.asarray(robot_linear) * t_d + b_inf_linear * (1.0 - t_b)
    water = np.asarray(b_inf_linear, float)
    return float(255.0 * np.linalg.norm(linear_to_srgb(robot) - linear_to_srgb(water)))


def visible_range_m(
    robot_linear: np.ndarray,
    beta_d_per_m: np.ndarray,
    beta_b_per_m: np.ndarray,
    b_inf_linear: np.ndarray,
    *,
    target_levels: float,
    longest_m: float,
) -> float:
    """The longest distance (m, up to ``longest_m``) at which a robot of linear radiance
    ``robot_linear`` (its colour as lit, before the water) is predicted to stand at least
    ``target_levels`` from the open water around it; 0.05 m when even that is too far."""

    def contrast(d: float) -> float:
        return predicted_contrast_levels(d, robot_linear, beta_d_per_m, beta_b_per_m, b_inf_linear)

    if contrast(longest_m) >= target_levels:
        return longest_m
    # Contrast falls with distance (the signal fades into the veil); bisect on a log scale.
    lo, hi = 0.05, longest_m
    if contrast(lo) < target_levels:
        return lo
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if contrast(mid) >= target_levels:
            lo = mid
        else:
            hi = mid
    return lo


class RobotNotVisible(RuntimeError):
    """A clip whose robot is visible in too few frames: it would be labelled with a message
    nobody can see."""

    def __init__(self, message: str, visible_frames: float):
        super().__init__(message)
        self.visible_frames = visible_frames
