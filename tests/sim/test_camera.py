import mujoco
import numpy as np
import pytest

from tests.conftest import make_scene
from toolkit.sim.camera import GLCamera, RaycastCamera, luma, make_camera
from toolkit.sim.drone import AIRFRAME_GROUP, HELPER_GROUP, DroneConfig
from toolkit.sim.families import FAMILIES, sample_scene
from toolkit.sim.scene import Obstacle
from toolkit.sim.world import build_model

OBSTACLE_LEVEL = 45  # level camera: obstacles >= 0.85 * 0.35 * 255 = 76, ground ~31, sky 0


def _world(scene, tilt=0.0):
    m = build_model(scene, DroneConfig(), 0.0025)
    d = mujoco.MjData(m)
    d.qpos[:3] = scene.start_position
    d.qpos[3:7] = [np.cos(tilt / 2), 0, np.sin(tilt / 2), 0]  # pitch
    mujoco.mj_forward(m, d)
    return m, d


def _gl_segmentation(m, d):
    """Which geom GL draws at each pixel, through MuJoCo's segmentation pass."""
    opt = mujoco.MjvOption()
    opt.geomgroup[AIRFRAME_GROUP] = opt.geomgroup[HELPER_GROUP] = 0
    with mujoco.Renderer(m, 72, 128) as r:
        r.enable_segmentation_rendering()
        r.update_scene(d, camera="front", scene_option=opt)
        seg = r.render()
    return np.where(seg[..., 1] == mujoco.mjtObj.mjOBJ_GEOM, seg[..., 0], -1)


@pytest.mark.parametrize("family", FAMILIES)
def test_gl_and_raycast_agree_on_obstacles(family):
    scene = sample_scene(family, 2)
    m, d = _world(scene)
    gl, rc = GLCamera(72, 128), RaycastCamera(72, 128)
    gl.bind(m, "front")
    rc.bind(m, "front")
    ground = m.geom("ground").id
    for tilt in (0.0, 0.3):
        d.qpos[3:7] = [np.cos(tilt / 2), 0, np.sin(tilt / 2), 0]
        mujoco.mj_forward(m, d)
        a, b = gl.render(d), rc.render(d)
        assert a.shape == b.shape == (72, 128) and a.dtype == b.dtype == np.uint8
        seen_rc = rc._geomid.reshape(72, 128)
        seen_gl = _gl_segmentation(m, d)
        obstacle_rc = (seen_rc >= 0) & (seen_rc != ground)
        obstacle_gl = (seen_gl >= 0) & (seen_gl != ground)
        assert obstacle_rc.any()
        assert (obstacle_gl == obstacle_rc).mean() > 0.98
        # Same geom per pixel, and the same shading up to rasterisation at edges.
        assert (seen_gl == seen_rc).mean() > 0.97
        assert np.abs(a.astype(int) - b).mean() < 4.0
    gl.close()


def test_camera_sees_the_obstacle_it_faces():
    scene = make_scene([Obstacle("sphere", (-6.0, 0.0, 1.5), (0.8,))])
    m, d = _world(scene)
    cam = RaycastCamera(72, 128)
    cam.bind(m, "front")
    img = cam.render(d)
    ys, xs = np.nonzero(img > OBSTACLE_LEVEL)
    assert abs(xs.mean() - 63.5) < 2 and abs(ys.mean() - 35.5) < 2
    # 0.8 m radius at 2 m: angular radius asin(0.4) ~ 23.6 deg; 64 px per unit tangent.
    width = xs.max() - xs.min() + 1
    expected = 2 * 64 * np.tan(np.arcsin(0.8 / (2.0 - 0.07)))
    assert abs(width - expected) <= 3
    assert img[0, 0] == 0  # sky is black


def test_pitching_moves_the_horizon():
    scene = make_scene()
    images = []
    for tilt in (0.0, 0.25):
        m, d = _world(scene, tilt)
        cam = RaycastCamera(72, 128)
        cam.bind(m, "front")
        images.append(cam.render(d))
    ground_rows = [(img[:, 64] > 0).sum() for img in images]
    assert ground_rows[1] > ground_rows[0] + 5  # nose down: more ground in view


def test_luma_and_factory():
    assert luma(np.array([[255, 255, 255]], np.uint8))[0] == 255
    assert luma(np.array([[0, 0, 0]], np.uint8))[0] == 0
    with pytest.raises(ValueError, match="camera must be one of"):
        make_camera("lidar", 72, 128)


@pytest.mark.parametrize("kind", ["raycast", "gl"])
def test_depth_is_inverse_distance_along_the_axis(kind):
    # A wall square to the view: its face is 3 m ahead of the body, the camera 0.07 m in front.
    scene = make_scene([Obstacle("box", (-4.9, 0.0, 1.5), (0.1, 1.0, 0.5))])
    m, d = _world(scene)
    cam = make_camera(kind, 72, 128, image="depth")
    cam.bind(m, "front")
    img = cam.render(d)
    expected = 127.5 / (3.0 - 0.07)  # 43.5: every pixel of a plane square to the axis
    wall = img[30:42, 54:74].astype(float)
    assert np.abs(wall - expected).max() <= 1.5
    assert img[0, 0] == 0  # nothing hit: 0, like the far clip
    assert img[-1, 64] > expected  # the ground below is nearer than the wall
    cam.close()


def test_depth_differs_from_gray_and_bad_kinds_fail():
    scene = make_scene([Obstacle("sphere", (-6.0, 0.0, 1.5), (0.8,))])
    m, d = _world(scene)
    gray, depth = RaycastCamera(72, 128), RaycastCamera(72, 128, image="depth")
    gray.bind(m, "front")
    depth.bind(m, "front")
    g, z = gray.render(d), depth.render(d)
    assert ((g > 0) == (z > 0)).all()  # the same pixels hit something
    assert not np.array_equal(g, z)
    with pytest.raises(ValueError, match="image must be one of"):
        make_camera("raycast", 72, 128, image="rgb")
