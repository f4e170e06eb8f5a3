"""The drone's front camera: uint8 72x128 grayscale, rendered by OpenGL or by raycasting.

Both share one look so that a policy can train on one and run on the other: flat gray
materials lit by a headlight along the view axis (ambient + diffuse * max(0, n . l)),
no shadows, no MSAA, black beyond the far clip. The airframe is hidden from its own camera.

`image="depth"` renders inverse depth instead, in the same uint8 shape: 127.5 / z for a
surface z metres ahead along the optical axis (255 at 0.5 m and nearer, 13 at 10 m), 0 where
nothing is hit.
"""

from __future__ import annotations

import mujoco
import numpy as np

from toolkit.sim.drone import AIRFRAME_GROUP, DEFAULT_IMAGE, HELPER_GROUP, IMAGES
from toolkit.sim.world import VIEW_DISTANCE
from toolkit.utils.errors import ConfigError

CAMERAS = ("gl", "raycast")
DEFAULT_CAMERA = "raycast"  # needs no OpenGL


def inverse_depth(z: np.ndarray) -> np.ndarray:
    """Depth along the optical axis (m; <= 0 or inf: no hit) -> uint8 127.5 / z."""
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where((z > 0) & np.isfinite(z), 127.5 / z, 0.0)
    return (np.minimum(v, 255.0) + 0.5).astype(np.uint8)


_LUMA = np.array([77, 150, 29], dtype=np.uint16)  # ITU-R 601 weights in 1/256


def luma(rgb: np.ndarray) -> np.ndarray:
    """uint8 (..., 3) RGB -> uint8 (...) gray, rounded as integer arithmetic does."""
    return ((rgb.astype(np.uint16) @ _LUMA + 128) >> 8).astype(np.uint8)


def _geom_gray(model: mujoco.MjModel) -> np.ndarray:
    """Per-geom gray level in [0, 1], from its material's colour when it has one."""
    rgb = model.geom_rgba[:, :3].copy()
    has_mat = model.geom_matid >= 0
    rgb[has_mat] = model.mat_rgba[model.geom_matid[has_mat], :3]
    return rgb @ (_LUMA / 256.0)


class RaycastCamera:
    """One `mj_multiRay` per frame from the camera origin, Lambert-shaded from hit normals.

    Needs no OpenGL. Rays see the same geoms the GL camera draws (groups 0-1, 3-4).
    """

    def __init__(self, height: int, width: int, image: str = DEFAULT_IMAGE) -> None:
        self.height, self.width, self.image = height, width, image
        self._n = height * width
        self._geomid = np.empty(self._n, dtype=np.int32)
        self._dist = np.empty(self._n, dtype=np.float64)
        self._normal = np.empty(3 * self._n, dtype=np.float64)
        self._group = np.ones(6, dtype=np.uint8)
        self._group[[AIRFRAME_GROUP, HELPER_GROUP]] = 0
        self._model = None

    def bind(self, model: mujoco.MjModel, camera: str) -> None:
        self._model = model
        self._cam = model.camera(camera).id
        self._body = int(model.cam_bodyid[self._cam])
        fovy = np.radians(model.cam_fovy[self._cam])
        f = (self.height / 2) / np.tan(fovy / 2)
        j, i = np.meshgrid(np.arange(self.width), np.arange(self.height))
        # Camera frame: x right, y up, looking along -z. Pixel centres sit at +0.5.
        dirs = np.stack(
            [
                (j + 0.5 - self.width / 2) / f,
                -(i + 0.5 - self.height / 2) / f,
                -np.ones_like(j, float),
            ],
            axis=-1,
        ).reshape(-1, 3)
        self._dirs_cam = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        self._vec = np.empty_like(self._dirs_cam)
        vis = model.vis.headlight
        self._ambient = float(vis.ambient[0])
        self._diffuse = float(vis.diffuse[0])
        # Index -1 (no hit) maps to the last entry: black sky.
        self._gray255 = np.append(_geom_gray(model), 0.0) * 255.0

    def render(self, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        rot = data.cam_xmat[self._cam].reshape(3, 3)
        np.matmul(self._dirs_cam, rot.T, out=self._vec)
        mujoco.mj_multiRay(
            self._model,
            data,
            data.cam_xpos[self._cam],
            self._vec.reshape(-1),
            self._group,
            1,
            self._body,
            self._geomid,
            self._dist,
            self._normal,
            self._n,
            VIEW_DISTANCE,
        )
        if self.image == "depth":  # ray length times cos(angle to the axis) is z
            z = np.where(self._geomid >= 0, self._dist * -self._dirs_cam[:, 2], 0.0)
            img = inverse_depth(z).reshape(self.height, self.width)
            if out is None:
                return img
            out[...] = img
            return out
        # Headlight: light travels along the view axis, so n . l = -n . forward = n . z_cam.
        shade = self._normal.reshape(-1, 3) @ rot[:, 2]
        np.maximum(shade, 0.0, out=shade)
        shade *= self._diffuse
        shade += self._ambient
        np.minimum(shade, 1.0, out=shade)
        shade *= self._gray255[self._geomid]  # no hit (-1) picks the black sky entry
        shade += 0.5
        img = shade.astype(np.uint8).reshape(self.height, self.width)
        if out is None:
            return img
        out[...] = img
        return out

    def close(self) -> None:
        self._model = None


class GLCamera:
    """MuJoCo's OpenGL renderer on one offscreen context, kept for the env's lifetime.

    Set MUJOCO_GL=egl (or osmesa) in the environment before mujoco is first imported.
    """

    def __init__(self, height: int, width: int, image: str = DEFAULT_IMAGE) -> None:
        self.height, self.width, self.image = height, width, image
        try:
            self._gl = mujoco.GLContext(width, height)
        except Exception as e:  # the backend raises many kinds
            raise RuntimeError(
                f"camera='gl' could not create an OpenGL context ({e}); set MUJOCO_GL=egl "
                "before mujoco is imported, or use camera='raycast'"
            ) from None
        self._gl.make_current()
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._depth = np.empty((height, width), dtype=np.float32)
        self._con = None
        self._opt = mujoco.MjvOption()
        self._opt.geomgroup[AIRFRAME_GROUP] = 0
        self._opt.geomgroup[HELPER_GROUP] = 0
        self._opt.sitegroup[:] = 0
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED

    def bind(self, model: mujoco.MjModel, camera: str) -> None:
        self._gl.make_current()
        if self._con is not None:
            self._con.free()
        self._model = model
        self._scn = mujoco.MjvScene(model, maxgeom=model.ngeom + 16)
        for flag in ("mjRND_SHADOW", "mjRND_REFLECTION", "mjRND_SKYBOX", "mjRND_HAZE", "mjRND_FOG"):
            self._scn.flags[getattr(mujoco.mjtRndFlag, flag)] = 0
        self._con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._con)
        self._cam.fixedcamid = model.camera(camera).id
        extent = model.stat.extent
        self._near, self._far = model.vis.map.znear * extent, model.vis.map.zfar * extent

    def render(self, data: mujoco.MjData, out: np.ndarray | None = None) -> np.ndarray:
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self._model, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scn
        )
        mujoco.mjr_render(self._rect, self._scn, self._con)
        if self.image == "depth":
            mujoco.mjr_readPixels(None, self._depth, self._rect, self._con)
            # The depth buffer is nonlinear in z; the far plane means no hit.
            d = self._depth[::-1].astype(np.float64)  # OpenGL rows run bottom-up
            z = self._near / (1.0 - d * (1.0 - self._near / self._far))
            img = inverse_depth(np.where(d >= 1.0, 0.0, z))
        else:
            mujoco.mjr_readPixels(self._rgb, None, self._rect, self._con)
            img = luma(self._rgb[::-1])  # OpenGL rows run bottom-up
        if out is None:
            return img
        out[...] = img
        return out

    def close(self) -> None:
        if self._con is not None:
            self._gl.make_current()
            self._con.free()
            self._con = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None


class ChaseCamera:
    """The view for people (`render()`): behind and above the drone, looking along the
    course, 320x240 RGB through MuJoCo's renderer."""

    def __init__(self, model: mujoco.MjModel, yaw: float) -> None:
        self.renderer = mujoco.Renderer(model, height=240, width=320)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.cam.trackbodyid = model.body("drone").id
        self.cam.distance, self.cam.elevation = 3.5, -18.0
        self.cam.azimuth = float(np.degrees(yaw))

    def render(self, data: mujoco.MjData) -> np.ndarray:
        self.renderer.update_scene(data, camera=self.cam)
        return self.renderer.render()

    def close(self) -> None:
        self.renderer.close()


def make_camera(
    kind: str, height: int, width: int, image: str = DEFAULT_IMAGE
) -> RaycastCamera | GLCamera:
    if image not in IMAGES:
        raise ConfigError(f"image must be one of {', '.join(IMAGES)}, got {image!r}")
    if kind == "raycast":
        return RaycastCamera(height, width, image)
    if kind == "gl":
        return GLCamera(height, width, image)
    raise ConfigError(f"camera must be one of {', '.join(CAMERAS)}, got {kind!r}")
