"""Probe v27: probe v26's seed-1 mirrored round 1 on 60 scenes per row, read as 20 seen
and 40 fresh beside probe v19's arms. Evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v27, study
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v19 import _eval, v19_docs


def test_it_flies_the_first_60_scenes_of_every_suite_and_needs_probe_v26(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(
        probe_v27, "evaluate", lambda out, arm, seed, policy, suites, s, w: calls.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    policy = tmp_path / "round"
    with pytest.raises(SystemExit, match="probe_v26 --seeds 0 1"):
        probe_v27.run_probe(tmp_path, SCALE, 1, policy)
    policy.mkdir()
    (policy / "actor.safetensors").write_bytes(b"")
    probe_v27.run_probe(tmp_path, SCALE, 1, policy)
    assert calls == [("mirror-s1", 0, str(policy), study.SUITES, 60)]


@pytest.mark.parametrize(("fresh_wins", "verdict"), [(36, "would replace"), (32, "does not")])
def test_the_probe_tables_it_beside_probe_v19_and_applies_the_rule(tmp_path, fresh_wins, verdict):
    out = tmp_path / "out"
    _eval(out, "mirror-s1", 16, fresh_wins)  # seen 80%; fresh 90% or 80%
    docs = v19_docs(tmp_path)
    text = probe_v27.write_probe(out, docs, SCALE).read_text()
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n != "arm"] == [
        "straight (seen)", "shipped (seen)", "mirror-s1 (seen)",
        "straight (fresh)", "shipped (fresh)", "mirror-s1 (fresh)"]  # fmt: skip
    assert f"80% on the seen scenes, {fresh_wins / 40:.0%} on the fresh ones" in text
    assert "(the shipped policy: 75%)" in text
    assert f"the round {verdict}" in text
    data = json.loads((docs / "probe_v27.json").read_text())
    assert data["verdict"].startswith(verdict) and data["ships_at"] == 0.82
