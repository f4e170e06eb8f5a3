"""Probe v54: probe v53's turning-camera recipe with the actor in the velocity frame,
against `bc-more` on the fresh scenes, `bc-yaw` beside it. The `toolkit` calls and
evaluations are recorded, not run."""

import json

from experiments import probe_v28, probe_v53, probe_v54, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval
from tests.experiments.test_probe_v42 import bc_more_docs


def test_only_the_first_cycle_names_the_frame(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v53, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy))))  # fmt: skip
    out = tmp_path / "out"
    probe_v54.run_probe(out, SCALE, workers=1, seeds=(1,))
    collects = [a for _, a in calls if a[0] == "collect"]
    assert collects and {_flag(a, "--yaw") for a in collects} == {"velocity"}
    first, second = (a for _, a in calls if a[0] == "pretrain")
    assert _flag(first, "--frame") == "velocity" and "--init" not in first
    # The second cycle keeps its init's network, frame included (pretrain refuses both).
    assert "--frame" not in second and _flag(second, "--init") == str(out / "bc-yaw-frame-bc-s1")
    assert {_flag(a, "--precision") for a in (first, second)} == {"fp32"}
    assert evals == [("bc-yaw-frame", 1, str(out / "bc-yaw-frame-s1"))]


def test_rule_against_bc_more_with_bc_yaw_beside(tmp_path):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    (docs / "walls_view.json").write_text(json.dumps({"failed": [50, 51]}))
    v53 = tmp_path / "v53"
    _eval(v53, "bc-yaw", 16, 20, seed=0)
    parts = probe_v28.split(v53, SCALE, "bc-yaw")
    (docs / "probe_v53.json").write_text(json.dumps(
        {"arms": parts, "fresh_by_seed": {"bc-yaw": {"0": 0.5}}}))  # fmt: skip
    for seed in range(3):
        _eval(out, "bc-yaw-frame", 16, 32, seed=seed)
    text = probe_v54.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v54.json").read_text())
    assert "| seed | bc-yaw-frame | bc-yaw | bc-more | shipped recipe |" in text
    assert "| 0 | 80% | 50% | 75% | 75% |" in text and "| 2 | 80% | – | 75% | 75% |" in text
    assert data["frame_adds"]["adopt"] is True  # +5 points on every seed
    assert "the turning camera in its own frame is worth adopting." in text
    assert "| bc-yaw (fresh) | " in text and "| bc-yaw-frame (fresh) | " in text
    assert data["hard_walls"] == {"scenes": 2, "seeds": 3, "flown_by_some": 2,
                                  "flown_by_all": 2}  # fmt: skip
