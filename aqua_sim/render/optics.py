"""Underwater image formation from a rendered RGB image and its metric depth.

The model is the revised underwater image formation model of Akkaynak & Treibitz (2018),
per colour channel c and pixel:

    I_c = J_c exp(-beta_D,c d) + B_inf,c (1 - exp(-beta_B,c d))

with d the range along the pixel's ray (m), J the radiance the object would have without water
(the GL render, linearised), beta_D the attenuation of the direct signal and beta_B the
backscatter coefficient, which the revised model keeps separate. Pixels that see no geometry
are at infinite range and show B_inf. The light that reaches an object also falls off with its
depth below the surface (downwelling attenuation), so deeper surfaces are darker and bluer.

Coefficients per Jerlov (1976) water type are those used to synthesise the UWCNN training
data: Li, Anwar & Porikli, "Underwater scene prior inspired deep underwater image and video
enhancement", Pattern Recognition 98 (2020) 107038, Table 1, which lists the normalised
residual energy ratio N(lambda) per metre at 650, 525 and 450 nm (R, G, B); the attenuation is
beta = -ln N. Type I gives 0.163 / 0.040 / 0.018 per metre (red fades first), type 9C
0.598 / 0.777 / 1.238 (turbid coastal water, blue fades first).

On top: marine snow (drifting particles, fixed in the water, consistent across frames),
caustics on surfaces in shallow water, mild blur and shot + read sensor noise. Everything random
comes from a ``numpy.random.Generator`` passed in. Arrays are float32, work buffers are
preallocated, so one 320 x 256 frame costs about a millisecond (see BENCHMARKS.md).
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

#: Normalised residual energy ratio per metre (R 650 nm, G 525 nm, B 450 nm); Li et al. 2020,
#: Table 1, after Jerlov's ocean (I-III) and coastal (1C-9C) water types.
JERLOV_RESIDUAL_PER_M = {
    "I": (0.85, 0.961, 0.982),
    "IA": (0.84, 0.955, 0.975),
    "IB": (0.83, 0.95, 0.968),
    "II": (0.80, 0.925, 0.94),
    "III": (0.75, 0.885, 0.89),
    "1C": (0.75, 0.885, 0.875),
    "3C": (0.71, 0.82, 0.80),
    "5C": (0.67, 0.73, 0.67),
    "7C": (0.62, 0.61, 0.50),
    "9C": (0.55, 0.46, 0.29),
}
#: Range (m) given to pixels that see no geometry; exp(-beta * BACKGROUND_RANGE_M) is 0.
BACKGROUND_RANGE_M = 1.0e4
_MAX_LIGHT_GAIN = 3.0  # cap on the downwelling gain of surfaces shallower than the reference
_CAUSTIC_FADE_M = 4.0  # caustic contrast falls by e over this depth (defocus of the network)
_CAUSTIC_TILES = 5
_CAUSTIC_STEP = 4  # caustics are computed on every 4th pixel and upsampled


def jerlov_attenuation_per_m(water_type: str) -> np.ndarray:
    """(3,) attenuation coefficients (1/m, R G B) of one Jerlov water type."""
    return -np.log(np.asarray(JERLOV_RESIDUAL_PER_M[water_type], np.float64)).astype(np.float32)


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """The sRGB transfer function inverted, for values in [0, 1]."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)


@dataclasses.dataclass(frozen=True)
class WaterOptics:
    """Per-channel optical properties of one water (linear RGB, 1/m)."""

    beta_d_per_m: np.ndarray  # (3,) direct-signal attenuation
    beta_b_per_m: np.ndarray  # (3,) backscatter coefficient
    b_inf: np.ndarray  # (3,) veiling light at infinity, linear
    veil_gradient: float = 0.0  # B_inf * (1 + g * up-component of the viewing ray)
    downwelling_per_m: np.ndarray | None = None  # (3,) diffuse attenuation of daylight
    reference_depth_m: float = 0.0  # depth at which the GL light is the true illumination

    @staticmethod
    def from_visibility(visibility, reference_depth_m: float) -> WaterOptics:
        """From a ``conditions.VisibilitySpec`` (B_inf given in display sRGB)."""
        beta = jerlov_attenuation_per_m(visibility.jerlov_type) * visibility.turbidity_scale
        return WaterOptics(
            beta_d_per_m=beta,
            beta_b_per_m=(beta * visibility.backscatter_ratio).astype(np.float32),
            b_inf=srgb_to_linear(visibility.b_inf).astype(np.float32),
            veil_gradient=visibility.veil_gradient,
            downwelling_per_m=beta,
            reference_depth_m=reference_depth_m,
        )


def underwater_image(j_linear: np.ndarray, range_m: np.ndarray, optics: WaterOptics) -> np.ndarray:
    """The revised model alone: (H, W, 3) linear radiance J and (H, W) range d (np.inf where
    there is no geometry) -> (H, W, 3) linear image. Reference version of ``ImageFormation``."""
    d = np.where(np.isfinite(range_m), range_m, BACKGROUND_RANGE_M)[..., None]
    direct = np.asarray(j_linear, np.float32) * np.exp(-optics.beta_d_per_m * d)
    return direct + optics.b_inf * (1.0 - np.exp(-optics.beta_b_per_m * d))


@dataclasses.dataclass(frozen=True)
class PinholeCamera:
    """MuJoCo's camera model: square pixels, vertical field of view, looking along -z."""

    width: int
    height: int
    fovy_rad: float

    @property
    def focal_px(self) -> float:
        return 0.5 * self.height / math.tan(0.5 * self.fovy_rad)

    def ray_slopes(self) -> tuple[np.ndarray, np.ndarray]:
        """x/z per column (right positive) and y/z per row (up positive) of pixel centres."""
        f = self.focal_px
        xs = (np.arange(self.width, dtype=np.float32) + 0.5 - 0.5 * self.width) / f
        ys = (0.5 * self.height - np.arange(self.height, dtype=np.float32) - 0.5) / f
        return xs, ys

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) points in the camera frame -> (N, 2) pixel coordinates (u right, v down;
        pixel (i, j) covers [j, j+1) x [i, i+1)) and (N,) depth along the optical axis."""
        depth = -points_cam[:, 2]
        safe = np.where(depth > 1e-6, depth, np.nan)
        f = self.focal_px
        u = 0.5 * self.width + f * points_cam[:, 0] / safe
        v = 0.5 * self.height - f * points_cam[:, 1] / safe
        return np.stack([u, v], axis=1), depth


def caustic_texture(rng: np.random.Generator, size_px: int = 128, cells: int = 24) -> np.ndarray:
    """A tileable caustic network in [0, 1]: bright ridges where two Voronoi cells meet, the
    shape light focused by surface waves takes. One texture repeat holds ``cells`` cells."""
    points = rng.random((cells, 2))
    g = (np.arange(size_px) + 0.5) / size_px
    gx, gy = np.meshgrid(g, g)
    dx = np.abs(gx[..., None] - points[:, 0])
    dy = np.abs(gy[..., None] - points[:, 1])
    dist = np.hypot(np.minimum(dx, 1 - dx), np.minimum(dy, 1 - dy))  # torus distance
    dist.sort(axis=-1)
    ridge = (dist[..., 1] - dist[..., 0]) * math.sqrt(cells)
    return np.exp(-ridge / 0.08).astype(np.float32)


class MarineSnow:
    """Particles fixed in the water, drifting with the current and sinking slowly.

    They fill a cube of half-size ``box_half_m`` that wraps around the camera, so the density is
    the same wherever the camera goes and a particle keeps its place in the water from one frame
    to the next. Dense water gets a smaller cube (at most ``max_particles``): far particles are
    lost in the veiling light anyway.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        density_per_m3: float,
        size_mm: tuple[float, float],
        current_m_s: np.ndarray,
        centre_m: np.ndarray,
        box_half_m: float = 4.0,
        max_particles: int = 1500,
    ):
        volume = (2 * box_half_m) ** 3
        if density_per_m3 * volume > max_particles:  # dense water: a smaller box (m)
            box_half_m = 0.5 * (max_particles / max(density_per_m3, 1e-9)) ** (1 / 3)
            volume = (2 * box_half_m) ** 3
        n = int(rng.poisson(density_per_m3 * volume)) if density_per_m3 > 0 else 0
        self.box_half_m = box_half_m
        pos0 = np.asarray(centre_m, float) + rng.uniform(-box_half_m, box_half_m, (n, 3))
        sink = rng.uniform(0.003, 0.02, n)  # m/s, typical marine-snow sinking speeds
        vel = np.asarray(current_m_s, float) + rng.normal(0.0, 0.01, (n, 3))
        vel[:, 2] -= sink
        self.pos0_m, self.vel_m_s = pos0.astype(np.float32), vel.astype(np.float32)
        self.radius_m = 0.5e-3 * rng.uniform(*size_mm, n)
        self.brightness = rng.uniform(0.5, 1.0, n)

    @property
    def count(self) -> int:
        return len(self.radius_m)

    def in_camera(self, t_s: float, cam_pos_m: np.ndarray, cam_rot: np.ndarray) -> np.ndarray:
        """(N, 3) particle positions in the camera frame at time ``t_s``."""
        h = self.box_half_m
        rel = self.pos0_m + self.vel_m_s * np.float32(t_s)
        rel -= (np.asarray(cam_pos_m) - h).astype(np.float32)
        np.mod(rel, np.float32(2 * h), out=rel)
        rel -= np.float32(h)
        return rel @ np.asarray(cam_rot, np.float32)


class ImageFormation:
    """Turns one GL frame (uint8 RGB + metric depth) into an underwater camera image.

    One instance per clip: it owns the caustic pattern, the marine snow and a bank of sensor
    noise drawn from the clip's generator, and preallocated float32 buffers for one size.
    """

    def __init__(
        self,
        camera: PinholeCamera,
        optics: WaterOptics,
        rng: np.random.Generator,
        *,
        caustics: float = 0.0,
        caustic_size_m: float = 0.8,
        snow: MarineSnow | None = None,
        read_noise: float = 0.0,
        shot_noise: float = 0.0,
        blur_px: float = 0.0,
        max_depth_m: float = 300.0,
    ):
        h, w = camera.height, camera.width
        self.camera, self.optics, self.snow = camera, optics, snow
        self.blur_px, self.read_noise, self.shot_noise = blur_px, read_noise, shot_noise
        self.max_depth_m = max_depth_m
        xs, ys = camera.ray_slopes()
        self._xs, self._ys = xs[None, :], ys[:, None]
        self._range_per_z = np.sqrt(1.0 + self._xs**2 + self._ys**2).astype(np.float32)
        lin = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
        self._to_linear = lin.reshape(256, 1)
        # Output: sqrt-encoded value (close to sRGB, so 8 bits suffice) -> sRGB byte.
        s = np.arange(256) / 255.0
        self._sqrt_to_srgb = np.round(255 * linear_to_srgb(s * s)).astype(np.uint8).reshape(256, 1)
        self._beta_d = optics.beta_d_per_m.astype(np.float32)
        self._beta_b = optics.beta_b_per_m.astype(np.float32)
        k = optics.downwelling_per_m
        self._k_down = np.zeros(3, np.float32) if k is None else k.astype(np.float32)
        self._b_inf = optics.b_inf.astype(np.float32)
        self._snow_rgb = np.clip(1.5 * self._b_inf + 0.25, 0, 1).astype(np.float32)
        # Channels stacked first, (3, H, W): numpy is slow on a trailing axis of 3.
        self._planes = np.empty((3, h, w), np.float32)
        self._planes2 = np.empty((3, h, w), np.float32)
        self._planes_tmp = np.empty((3, h, w), np.float32)
        col = (3, 1, 1)  # per-channel coefficients broadcast over a (3, H, W) stack
        self._neg_beta_d3 = -self._beta_d.reshape(col)
        self._neg_beta_b3 = -self._beta_b.reshape(col)
        self._k_down3 = self._k_down.reshape(col)
        self._b_inf3 = self._b_inf.reshape(col)
        self._bufs = [np.empty((h, w), np.float32) for _ in range(6)]
        self.caustics = caustics
        if caustics > 0:
            tile = caustic_texture(rng)
            self._caustic_mean = float(np.sqrt(tile).mean() ** 2)
            # Tiled 5 x 5 so that remap needs no wrapping (wrapping is slow in OpenCV); beyond
            # the tiles (> 10 caustic cells from the camera) the caustic gain is 1.
            self._caustic = np.tile(tile, (_CAUSTIC_TILES, _CAUSTIC_TILES))
            self._caustic_period_px = tile.shape[0]
            self._caustic_px_per_m = tile.shape[0] / (caustic_size_m * 5.0)
            self._caustic_flow = rng.normal(0.0, 1.0, (2, 2)) * 0.15  # m/s, two layers
        pad = 48
        # One bank of unit normal noise, shifted by a random offset every frame, scaled twice.
        noise = rng.standard_normal((3, h + pad, w + pad), dtype=np.float32)
        self._read_noise_bank = noise * np.float32(read_noise)
        self._shot_noise_bank = noise * np.float32(0.5 * shot_noise)
        self._ones = np.ones((h, w), np.float32)
        self._pad = pad

    # -- pieces ----------------------------------------------------------------------------

    def _caustic_gain(self, depth, cam_pos, R, t_s, below_m):
        """(H, W) multiplicative caustic light, computed at quarter resolution (the network's
        cells span tens of pixels at dataset sizes)."""
        st = _CAUSTIC_STEP
        z = depth[::st, ::st]
        xs, ys = self._xs[:, ::st], self._ys[::st, :]
        cam_x, cam_y = float(cam_pos[0]), float(cam_pos[1])
        wx = cam_x + z * (R[0, 0] * xs + R[0, 1] * ys - R[0, 2])
        wy = cam_y + z * (R[1, 0] * xs + R[1, 1] * ys - R[1, 2])
        k = self._caustic_px_per_m
        period = self._caustic_period_px
        layers = []
        for i, scale in enumerate((1.0, 1.7)):
            fx, fy = self._caustic_flow[i] * t_s
            # Texel coordinates relative to the camera's tile, centred in the tiled texture.
            ox = (cam_x + fx) * k * scale
            oy = (cam_y + fy) * k * scale
            cx = (ox % period) + period * (_CAUSTIC_TILES // 2) - ox
            cy = (oy % period) + period * (_CAUSTIC_TILES // 2) - oy
            mx = (wx * np.float32(k * scale) + np.float32(fx * k * scale + cx)).astype(np.float32)
            my = (wy * np.float32(k * scale) + np.float32(fy * k * scale + cy)).astype(np.float32)
            layers.append(
                cv2.remap(
                    self._caustic, mx, my, cv2.INTER_LINEAR, None, cv2.BORDER_CONSTANT,
                    self._caustic_mean,
                )
            )  # fmt: skip
        pattern = np.sqrt(layers[0] * layers[1]) / self._caustic_mean
        fade = self.caustics * np.exp(
            below_m[::st, ::st] * np.float32(-(1 / _CAUSTIC_FADE_M + self._beta_d[1]))
        )
        gain = 1.0 + fade * (pattern - 1.0)
        gain = cv2.resize(gain, (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_LINEAR)
        return np.maximum(gain, 0.0, out=gain)

    def _add_snow(self, planes, depth, cam_pos, R, t_s):
        cam = self.camera
        pts = self.snow.in_camera(t_s, cam_pos, R)
        uv, dist = cam.project(pts)
        h, w = depth.shape
        ok = (dist > 0.05) & (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
        if not ok.any():
            return
        uv, dist = uv[ok], dist[ok]
        col, row = uv[:, 0].astype(np.int64), uv[:, 1].astype(np.int64)
        front = dist < depth[row, col]  # hidden behind scenery otherwise
        col, row, dist = col[front], row[front], dist[front]
        radius_px = cam.focal_px * self.snow.radius_m[ok][front] / dist
        cover = np.minimum(np.pi * radius_px**2, 1.0) * self.snow.brightness[ok][front]
        flat = row * w + col
        pixels, inverse = np.unique(flat, return_inverse=True)
        total = np.minimum(np.bincount(inverse, cover), 1.0)
        trans = np.exp(-np.outer(dist, self._beta_d))  # (n, 3) particle -> camera
        for c, plane in enumerate(planes):
            seen = np.bincount(inverse, cover * trans[:, c])
            flat_plane = plane.reshape(-1)
            old = flat_plane[pixels]
            new = self._snow_rgb[c] * seen + self._b_inf[c] * (total - seen)
            flat_plane[pixels] = old * (1.0 - total) + new

    # -- the frame -------------------------------------------------------------------------

    def apply(
        self,
        rgb: np.ndarray,
        depth_m: np.ndarray,
        cam_pos_m: np.ndarray,
        cam_rot: np.ndarray,
        t_s: float,
        rng: np.random.Generator,
        far_m: float = np.inf,
    ) -> np.ndarray:
        """(H, W, 3) uint8 GL image and (H, W) depth along the optical axis (m; >= ``far_m``
        where no geometry) with the camera pose (``cam_rot`` maps camera to world, columns
        right, up, backward) -> (H, W, 3) uint8 underwater image."""
        o = self.optics
        rng_m, below, veil, tmp, ex, depth = self._bufs
        background = depth_m >= far_m
        np.minimum(depth_m, self.max_depth_m, out=depth)  # finite even where there is no geometry
        R = np.asarray(cam_rot, np.float32)
        np.multiply(depth, self._range_per_z, out=rng_m)
        np.copyto(rng_m, BACKGROUND_RANGE_M, where=background)
        # Up-component of each ray per metre along the optical axis -> depth below the surface
        # of what each pixel sees, and the veiling light's brightening towards the surface.
        np.add(R[2, 0] * self._xs, R[2, 1] * self._ys, out=tmp)
        tmp -= R[2, 2]
        np.divide(tmp, self._range_per_z, out=veil)
        cv2.scaleAdd(veil, o.veil_gradient, self._ones, dst=veil)
        np.multiply(depth, tmp, out=below)
        np.subtract(-float(cam_pos_m[2]), below, out=below)
        np.clip(below, 0.0, self.max_depth_m, out=below)
        gain = None
        if self.caustics > 0:
            # No geometry: depth is capped far away, where the pattern and its fade give 1.
            gain = self._caustic_gain(depth, cam_pos_m, R, t_s, below)
        below -= o.reference_depth_m
        j, ex3 = self._planes, self._planes2
        for c, channel in enumerate(cv2.split(rgb)):
            cv2.LUT(channel, self._to_linear, dst=j[c])
        # Direct signal: J exp(-beta_D d - K (z_below - z_ref)), the daylight gain capped.
        np.multiply(rng_m, self._neg_beta_d3, out=ex3)
        ex3 -= np.multiply(below, self._k_down3, out=self._planes_tmp)
        np.minimum(ex3, math.log(_MAX_LIGHT_GAIN), out=ex3)
        np.exp(ex3, out=ex3)
        j *= ex3
        if gain is not None:
            j *= gain
        # Backscatter: B_inf (1 + g up) (1 - exp(-beta_B d)).
        np.multiply(rng_m, self._neg_beta_b3, out=ex3)
        np.exp(ex3, out=ex3)
        np.subtract(1.0, ex3, out=ex3)
        ex3 *= veil
        ex3 *= self._b_inf3
        j += ex3
        if self.snow is not None and self.snow.count:
            self._add_snow(j, depth, cam_pos_m, R, t_s)
        if self.blur_px > 0:
            ksize = 3 if self.blur_px <= 0.8 else 5  # a 3 x 3 kernel holds 0.8 px to 1 %
            for c in range(3):
                cv2.GaussianBlur(j[c], (ksize, ksize), self.blur_px, dst=j[c])
        np.maximum(j, 0.0, out=j)
        h, w = j.shape[1:]
        if self.read_noise > 0:  # signal-independent, on the linear signal
            dy, dx = rng.integers(0, self._pad, 2)
            j += self._read_noise_bank[:, dy : dy + h, dx : dx + w]
            np.maximum(j, 0.0, out=j)
        np.sqrt(j, out=j)  # sqrt-encoded: close to sRGB, so 8 bits lose nothing visible
        if self.shot_noise > 0:
            # Photon noise, sigma^2 = shot^2 I, has the constant sigma shot / 2 on sqrt(I)
            # (variance stabilisation), so it is one add here.
            dy, dx = rng.integers(0, self._pad, 2)
            j += self._shot_noise_bank[:, dy : dy + h, dx : dx + w]
        out_planes = [cv2.convertScaleAbs(j[c], alpha=255.0) for c in range(3)]
        return cv2.LUT(cv2.merge(out_planes), self._sqrt_to_srgb)
