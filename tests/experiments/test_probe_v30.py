"""Probe v30: the shipped recipe on labels from an expert that slows near obstacles. The
`toolkit` calls and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v30, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval, v19_docs


def test_the_demos_and_the_relabels_come_from_the_slowing_expert(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(
        probe_v30, "evaluate", lambda out, arm, seed, policy, suites, s, w: evals.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    out = tmp_path / "out"
    probe_v30.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    assert [_flag(c, "--out") for c in collects] == [
        str(out / "demos-slow-columns"), str(out / "demos-slow-cylinders")]  # fmt: skip
    # probe v10's flights (the same seeds and noise) with the one change in the labels
    for c in collects:
        assert (_flag(c, "--seed"), _flag(c, "--action-noise")) == ("0", str(SCALE.noise))
        assert (_flag(c, "--velocity-gain"), _flag(c, "--expert-margin")) == ("0.0", "0.35")
        assert _flag(c, "--expert-slow") == "1.5"
    ((bc,), (dagger,)) = ([c for c in calls if c[0] == k] for k in ("pretrain", "dagger"))
    assert (_flag(bc, "--dataset"), _flag(bc, "--out")) == (str(out / "demos-slow"),
                                                            str(out / "bc-slow-s0"))  # fmt: skip
    assert (_flag(bc, "--steps"), _flag(bc, "--schedule"), _flag(bc, "--seed")) == (
        "6000", "cosine", "0")  # fmt: skip
    assert _flag(dagger, "--init") == str(out / "bc-slow-s0")
    assert (_flag(dagger, "--iterations"), _flag(dagger, "--family")) == ("2", "cylinders")
    assert (_flag(dagger, "--expert-slow"), _flag(dagger, "--expert-margin")) == ("1.5", "0.35")
    assert _flag(dagger, "--velocity-gain") == "0.0" and _flag(dagger, "--seed") == "0"
    # round 1 on probe v19's 60 scenes per row, before BC on the usual 20
    assert evals == [
        ("dagger-slow-it2", 0, str(out / "dagger-slow-s0-r1"), study.SUITES, 60),
        ("bc-slow", 0, str(out / "bc-slow-s0"), study.SUITES, 20),
        ("shipped", 0, str(study.SHIPPED), ("heldout",), 20),  # the pace reference
    ]


@pytest.mark.parametrize(
    ("fresh_wins", "verdict"),
    [(36, "better, and would replace"), (32, "better, but would not"), (28, "not better")],
)
def test_the_probe_tables_it_beside_probe_v19_and_applies_the_rules(tmp_path, fresh_wins, verdict):
    out = tmp_path / "out"
    _eval(out, "dagger-slow-it2", 16, fresh_wins, steps=90)
    _eval(out, "bc-slow", 14, 0)
    _eval(out, "shipped", 12, 0, steps=70)  # as in probe v19 (`v19_docs`)
    (out / "compute.jsonl").write_text(json.dumps({"command": "pretrain", "seconds": 600}))
    docs = v19_docs(tmp_path)
    (docs / "probe_v10.json").write_text(json.dumps({"wide_by_seed": {"0": 0.69}}))
    text = probe_v30.write_probe(out, docs, SCALE).read_text()
    names = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert [n for n in names if n != "arm"] == [
        "straight (seen)", "shipped (seen)", "dagger-slow-it2 (seen)",
        "straight (fresh)", "shipped (fresh)", "dagger-slow-it2 (fresh)"]  # fmt: skip
    assert f"80% on the seen scenes, {fresh_wins / 40:.0%} on the fresh ones" in text
    assert "(the shipped policy: 75%)" in text
    assert "held-out 70%, train/columns 70%, moved-start 70% (probe v10's BC without " in text
    assert "dagger-slow-it2 90 (seen), 91 (fresh); shipped 70 (seen)" in text
    assert "; the same success as probe v19's on every row)." in text
    lost = 7 * (40 - fresh_wins)  # every row's fresh failures; the shipped policy's 7 * 10
    assert f"obstacle: dagger-slow-it2 0 of {lost} (walls 0); shipped 0 of 70 (walls 0)." in text
    assert "Wall-clock minutes on 2 cores: pretrain 10.0; 10 in all." in text
    assert f"slowing is {verdict}" in text
    data = json.loads((docs / "probe_v30.json").read_text())
    assert data["verdict"].startswith(verdict) and data["slow"] == 1.5
    assert (data["better_at"], data["ships_at"], data["moved_at"]) == (0.79, 0.82, 0.9)
    assert data["pace"]["dagger-slow-it2"] == {"seen": 90.0, "fresh": 91.0}
