"""The dataset schema (DESIGN §5), one place for writers and readers to agree on.

lerobot treats single-channel uint8 arrays as depth maps; frames are therefore handed to it
as PIL mode "L" images, which it stores as grayscale PNGs (its stats come out (3, 1, 1)).
"""

from __future__ import annotations

import numpy as np

from toolkit.sim.drone import DEFAULT_HFOV, DEFAULT_IMAGE, DEFAULT_YAW

FPS = 10
REPO_ID = "local/uav-expert"  # lerobot wants one; our datasets live on disk, never on the Hub
TASK = "fly to the goal and avoid obstacles"
IMAGE_KEY = "observation.images.front"
HFOV_INFO = "camera.hfov_deg"  # the frames' field of view, in their feature's info
YAW_INFO = "camera.yaw"  # where the camera pointed ("goal" or "velocity"), likewise
STATE_KEY = "observation.state"
SCENE_KEY = "scene_spec"  # the episode's toolkit-scene/1 JSON, on every frame
# The expert's own command. `action` is what was sent to the env; the two differ only in
# flights collected with `--action-noise` (DART-style noise injection: the executed action
# is perturbed, the label stays the expert's correction), so transitions stay exact for RL
# while BC learns to recover from states the clean expert never visits.
EXPERT_ACTION_KEY = "action.expert"
STATE_NAMES = ["x", "y", "z", "vx", "vy", "vz", "goal_dx", "goal_dy", "goal_dz"]


def features(
    height: int = 72,
    width: int = 128,
    image: str = DEFAULT_IMAGE,
    hfov_deg: float = DEFAULT_HFOV,
    yaw: str = DEFAULT_YAW,
) -> dict:
    """The features of a dataset whose frames are `image` ("gray" or "depth") from a camera
    `hfov_deg` degrees across, pointed by `yaw`. The kind is the image's channel name
    ("channels", as the first datasets wrote it, for gray); the field of view and the yaw
    are its `info` (each absent at its default, as before it existed), so they travel with
    lerobot's metadata and lerobot's merge refuses to mix them."""
    frames = {
        "dtype": "image",
        "shape": (height, width, 1),
        "names": ["height", "width", "depth" if image == "depth" else "channels"],
    }
    info = {HFOV_INFO: float(hfov_deg)} if hfov_deg != DEFAULT_HFOV else {}
    if yaw != DEFAULT_YAW:
        info[YAW_INFO] = yaw
    if info:
        frames["info"] = info
    return {
        IMAGE_KEY: frames,
        STATE_KEY: {"dtype": "float32", "shape": (9,), "names": STATE_NAMES},
        "action": {"dtype": "float32", "shape": (3,), "names": ["vx", "vy", "vz"]},
        EXPERT_ACTION_KEY: {"dtype": "float32", "shape": (3,), "names": ["vx", "vy", "vz"]},
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
        "next.success": {"dtype": "bool", "shape": (1,), "names": None},
        # The episode hit its step limit: its last state is not terminal (Gymnasium's
        # `truncated`). A crash is `next.done` and neither success nor truncation.
        "next.truncated": {"dtype": "bool", "shape": (1,), "names": None},
        SCENE_KEY: {"dtype": "string", "shape": (1,), "names": None},
    }


def frame(
    image: np.ndarray,
    state,
    action,
    reward: float,
    done: bool,
    success: bool,
    scene_json: str,
    expert_action=None,
    truncated: bool = False,
) -> dict:
    from PIL import Image

    return {
        IMAGE_KEY: Image.fromarray(np.ascontiguousarray(image), mode="L"),
        STATE_KEY: np.asarray(state, dtype=np.float32),
        "action": np.asarray(action, dtype=np.float32),
        EXPERT_ACTION_KEY: np.asarray(
            action if expert_action is None else expert_action, np.float32
        ),
        "next.reward": np.array([reward], dtype=np.float32),
        "next.done": np.array([done]),
        "next.success": np.array([success]),
        "next.truncated": np.array([truncated]),
        SCENE_KEY: scene_json,
        "task": TASK,
    }


def image_kind(info: dict) -> str:
    """ "gray" or "depth", from a dataset's meta/info.json."""
    names = info.get("features", {}).get(IMAGE_KEY, {}).get("names") or []
    return "depth" if "depth" in names else DEFAULT_IMAGE


def image_hfov(info: dict) -> float:
    """The camera's horizontal field of view (degrees), from a dataset's meta/info.json."""
    frames = info.get("features", {}).get(IMAGE_KEY, {})
    return float((frames.get("info") or {}).get(HFOV_INFO, DEFAULT_HFOV))


def image_yaw(info: dict) -> str:
    """Where the frames' camera pointed, "goal" or "velocity", from meta/info.json."""
    frames = info.get("features", {}).get(IMAGE_KEY, {})
    return str((frames.get("info") or {}).get(YAW_INFO, DEFAULT_YAW))
