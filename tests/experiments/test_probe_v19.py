"""Probe v19: the shipped policy and the straight line on the first 60 scenes of every
row, read as the 20 seen ones and 40 fresh ones. Evaluations are recorded, not run."""

import json

from experiments import probe_v19, study
from experiments.results import ROW_ORDER
from tests.experiments.test_probe_v5 import SCALE
from tests.experiments.test_probe_v13 import reference_docs


def test_both_arms_fly_the_first_60_scenes_of_every_suite(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(
        probe_v19, "evaluate", lambda out, arm, seed, policy, suites, s, w: calls.append(
            (arm, seed, policy, suites, s.eval_episodes))
    )  # fmt: skip
    probe_v19.run_probe(tmp_path, SCALE, workers=1)
    assert calls == [
        ("straight", 0, "straight", study.SUITES, 60),
        ("shipped", 0, str(study.SHIPPED), study.SUITES, 60),
    ]


def _eval(out, arm, wins_seen, wins_fresh, seed=0, steps=None):
    """60 episodes per row on `seed`: the first `wins_seen` of the seen 20 and the first
    `wins_fresh` of the fresh 40 succeed (each `steps` long, where given). `wins_fresh` may
    be a {row: wins} dict instead."""
    fresh = wins_fresh if isinstance(wins_fresh, dict) else dict.fromkeys(ROW_ORDER, wins_fresh)
    for suite, rows in (("train", ROW_ORDER[:1]), ("heldout", ROW_ORDER[1:6]),
                        ("moved-start", ROW_ORDER[6:])):  # fmt: skip
        where = out / "eval" / f"{arm}-{seed}" / suite
        where.mkdir(parents=True)
        eps = [
            {"row": row, "index": k, "collision": not ok, "success": ok}
            | ({} if steps is None else {"steps": steps + (k >= 20)})
            for row in rows
            for k in range(60)
            for ok in [k < wins_seen if k < 20 else k - 20 < fresh[row]]
        ]
        (where / "results.json").write_text(json.dumps({"episodes": eps}))


def v19_docs(tmp_path):
    """docs/ (with figures/) holding a probe_v19.json of the straight line (seen 20%, fresh
    10%) and the shipped policy (seen 60%, fresh 75%)."""
    v19 = tmp_path / "v19"
    for arm, seen, fresh in (("straight", 4, 4), ("shipped", 12, 30)):
        _eval(v19, arm, seen, fresh)
    docs = tmp_path / "docs"
    (docs / "figures").mkdir(parents=True)
    parts = probe_v19.split(v19, SCALE, ("straight", "shipped"))
    assert set(parts) == {f"{a} ({p})" for a in ("straight", "shipped") for p in ("seen", "fresh")}
    (docs / "probe_v19.json").write_text(json.dumps({"arms": parts}))
    return docs


def test_the_probe_splits_seen_from_fresh_scenes_and_checks_probe_v12(tmp_path):
    out = tmp_path / "out"
    _eval(out, "straight", 4, 4)  # 20% and 10%
    _eval(out, "shipped", 12, 32)  # 60% and 80%
    docs = reference_docs(tmp_path)  # probe v12's shipped policy: 60% on every row
    text = probe_v19.write_probe(out, docs, SCALE).read_text()
    table = [line for line in text.splitlines() if line[:2] == "| "]
    assert [line.split(" | ")[0][2:] for line in table if not line.startswith("| arm ")] == [
        "straight (seen)", "shipped (seen)", "straight (fresh)", "shipped (fresh)"]  # fmt: skip
    shipped_fresh = next(line for line in table if line.startswith("| shipped (fresh)"))
    assert shipped_fresh.endswith("| 80% |") and "**80%" in shipped_fresh  # beats 10%
    assert "probe v12's evaluation 60%: the same on every row" in text
    assert "Held-out mean of rows: 60% on the seen scenes, 80% on the fresh ones " in text
    assert "(the straight line: 20% and 10%)" in text
    data = json.loads((docs / "probe_v19.json").read_text())
    assert data["heldout"]["shipped (fresh)"] == 0.8 and data["seen"] == 20
    assert data["arms"]["shipped (seen)"]["rows"]["heldout/walls"]["episodes"] == 20
    _eval(tmp_path / "other", "straight", 4, 4)
    _eval(tmp_path / "other", "shipped", 13, 32)  # 65% on the seen scenes, not probe v12's
    text = probe_v19.write_probe(tmp_path / "other", docs, SCALE).read_text()
    assert "not the same on every row: the evaluation has changed." in text
