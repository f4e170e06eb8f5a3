"""The expert's label at every state a policy visits, beside the policy's own action:
DAgger's quantity, and where a policy's crashes come from (`toolkit eval --expert-labels`)."""

from __future__ import annotations

import numpy as np

from toolkit.sim.scene import Scene


class LabelRecorder:
    """`on_step` for `run_episode`: keeps each step's flown action and `teacher`'s label
    for the same observation."""

    def __init__(self, teacher) -> None:
        self.teacher = teacher
        self.actions: list[np.ndarray] = []
        self.expert: list[np.ndarray] = []

    def reset(self, scene: Scene) -> None:
        self.teacher.reset(scene)
        self.actions, self.expert = [], []

    def on_step(self, obs: dict, action: np.ndarray, *_) -> None:
        self.actions.append(np.asarray(action, np.float64))
        self.expert.append(np.asarray(self.teacher.act(obs), np.float64))

    def record(self) -> dict:
        """`label_mse` (the MSE of the flown actions to the labels, in action units) and
        the `labels` themselves."""
        actions = np.array(self.actions).reshape(-1, 3)
        expert = np.array(self.expert).reshape(-1, 3)
        mse = float(np.mean((actions - expert) ** 2)) if len(actions) else 0.0
        pairs = {"actions": actions.round(3).tolist(), "expert": expert.round(3).tolist()}
        return {"label_mse": mse, "labels": pairs}
