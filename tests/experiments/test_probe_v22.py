"""Probe v22: the shipped policy through `toolkit steer` at two gains, on probe v19's 60
scenes per row. The `toolkit` calls and evaluations are recorded, not run."""

import json

from experiments import probe_v19, probe_v22, study
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v13 import reference_docs
from tests.experiments.test_probe_v19 import _eval


def test_each_gain_wraps_the_shipped_policy_and_flies_60_scenes_per_row(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(probe_v22, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(
        probe_v22, "evaluate", lambda out, arm, seed, policy, suites, s, w: evals.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    probe_v22.run_probe(tmp_path, SCALE, workers=1)
    assert calls == [
        ("steer", str(study.SHIPPED), "--gain", str(g), "--out", str(tmp_path / f"steered-{n}"))
        for g, n in ((1.5, "1.5"), (2.0, "2"))
    ]
    assert evals == [
        (f"steered-{n}", 0, str(tmp_path / f"steered-{n}"), study.SUITES, 60) for n in ("1.5", "2")
    ]


def test_the_probe_tables_seen_and_fresh_beside_probe_v19_and_applies_the_rule(tmp_path):
    v19 = tmp_path / "v19"
    _eval(v19, "straight", 4, 4)  # 20% and 10%
    _eval(v19, "shipped", 15, 30)  # 75% and 75%
    docs = reference_docs(tmp_path)
    probe_v19.write_probe(v19, docs, SCALE)
    out = tmp_path / "out"
    _eval(out, "steered-1.5", 17, 32)  # 85% and 80%, but moved-start 85% is below 90%
    _eval(out, "steered-2", 10, 20)  # 50% and 50%
    text = probe_v22.write_probe(out, docs, SCALE).read_text()
    table = [line for line in text.splitlines() if line[:2] == "| "]
    names = [line.split(" | ")[0][2:] for line in table if not line.startswith("| arm ")]
    assert names == [f"{a} ({p})" for p in ("seen", "fresh")
                     for a in ("straight", "shipped", "steered-1.5", "steered-2")]  # fmt: skip
    assert next(x for x in table if x.startswith("| steered-2 (fresh)")).endswith("| 50% |")
    # every row of the fake evaluations has the same rate, moved-start's 85% included
    assert (
        "- steered-1.5: seen 85% held-out and 85% moved-start, fresh 80% held-out (the shipped "
        "policy: 75% and 75%): it does not pass" in text
    )
    assert "- steered-2: seen 50% held-out and 50% moved-start, fresh 50%" in text
    assert "crashed out of the flight volume rather than into an obstacle, all rows and" in text
    assert "- steered-2: 0 of 210 (walls 0)" in text  # 30 failures on each of 7 rows
    data = json.loads((docs / "probe_v22.json").read_text())
    assert data["gains"] == [1.5, 2.0] and set(data["arms"]) == {
        f"steered-{g} ({p})" for g in ("1.5", "2") for p in ("seen", "fresh")}  # fmt: skip
    _eval(tmp_path / "pass", "steered-1.5", 19, 32)  # 95% and 80%
    text = probe_v22.write_probe(tmp_path / "pass", docs, SCALE).read_text()
    assert "- steered-1.5: seen 95% held-out and 95% moved-start, fresh 80% held-out" in text
    assert "(the shipped policy: 75% and 75%): it passes" in text
    assert "- steered-2" not in text  # not flown there yet


def test_the_verdict_waits_for_both_parts():
    assert probe_v22.verdict("steered-2", {}, {"steered-2 (seen)": 0.9}) is None
