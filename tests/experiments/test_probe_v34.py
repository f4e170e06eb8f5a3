"""Probe v34: the shipped BC recipe on four times the demos at four times the steps. The
`toolkit` calls are recorded, not run."""

import json

from experiments import probe_v34, study
from experiments.results import ROW_ORDER
from experiments.study import Scale
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v13 import _losses, reference_docs
from tests.experiments.test_results import _eval, _flights


def test_four_collect_seeds_per_family_feed_one_bc_at_four_times_the_steps(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v34, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, policy, s.eval_episodes))))  # fmt: skip
    fences = []
    monkeypatch.setattr(probe_v34, "make_fenced", lambda run, out, m, r: fences.append((run, m, r)))
    out = tmp_path / "out"
    probe_v34.run_probe(out, SCALE, workers=1)
    collects = [c for c in calls if c[0] == "collect"]
    flown = [(_flag(c, "--family"), _flag(c, "--seed"), _flag(c, "--out")) for c in collects]
    # seed 0 is the shipped demos; seeds 1-3 fly new scenes of the same families
    assert flown == [
        (f, str(k), str(out / (f"demos-wide-{f}" + (f"-seed{k}" if k else ""))))
        for f in ("columns", "cylinders")
        for k in range(4)
    ]
    assert {_flag(c, "--expert-margin") for c in collects} == {"0.35"}
    assert {_flag(c, "--velocity-gain") for c in collects} == {"0.0"}
    (merge,) = [c for c in calls if c[0] == "dataset"]
    assert merge[2] == str(out / "demos-wide-x4") and len(merge) == 3 + 8
    (bc,) = [c for c in calls if c[0] == "pretrain"]
    assert _flag(bc, "--dataset") == str(out / "demos-wide-x4")
    assert (_flag(bc, "--steps"), _flag(bc, "--schedule"), _flag(bc, "--lr")) == (
        "24000",
        "cosine",
        "0.0003",
    )
    (dagger,) = [c for c in calls if c[0] == "dagger"]
    assert _flag(dagger, "--init") == str(out / "bc-wide-x4-s0")
    assert _flag(dagger, "--dataset") == str(out / "demos-wide-x4")
    assert _flag(dagger, "--out") == str(out / "dagger-x4-s0-r1")
    # the shipped policy's round 1: the same seed, family, radius and relabelling expert
    assert (_flag(dagger, "--seed"), _flag(dagger, "--family")) == ("0", "cylinders")
    assert (_flag(dagger, "--fallback-step"), _flag(dagger, "--iterations")) == ("1.0", "2")
    assert (_flag(dagger, "--expert-margin"), _flag(dagger, "--velocity-gain")) == ("0.35", "0.0")
    n = SCALE.eval_episodes
    assert evals == [
        ("straight", "straight", n),
        ("bc-wide-x4", str(out / "bc-wide-x4-s0"), n),
        ("dagger-x4-it2", str(out / "dagger-x4-s0-r1"), n),
        # the round again on probe v19's scenes: the seen ones, then as many fresh twice over
        ("dagger-x4-60", str(out / "dagger-x4-s0-r1"), 3 * n),
        # ... and fenced at the defaults, as the README flies the shipped policy
        ("dagger-x4-60-fenced", str(out / "dagger-x4-fenced-run"), 3 * n),
    ]
    assert fences == [(out / "dagger-x4-s0-r1", 0.5, 1.0)]


def _scenes(out, arm, seen_wins, fresh_wins, seed=0):
    """An evaluation of 20 seen then 40 fresh scenes per row (probe v19's): the first
    `seen_wins` of every 4 seen scenes succeed, and `fresh_wins` of every 4 fresh ones."""
    for suite, rows in (("train", ROW_ORDER[:1]), ("heldout", ROW_ORDER[1:6]),
                        ("moved-start", ROW_ORDER[6:])):  # fmt: skip
        where = out / "eval" / f"{arm}-{seed}" / suite
        where.mkdir(parents=True)
        wins = [k % 4 < (seen_wins if k < 20 else fresh_wins) for k in range(60)]
        episodes = [{"row": row, "index": k, "success": w, "collision": not w}
                    for row in rows for k, w in enumerate(wins)]  # fmt: skip
        (where / "results.json").write_text(json.dumps({"episodes": episodes}))


def test_the_smoke_scale_keeps_its_own_steps():
    assert probe_v34.steps(Scale()) == 24000
    assert probe_v34.steps(Scale(bc_steps=20)) == 20


def test_the_probe_judges_its_bc_by_the_rule_set_before_the_run(tmp_path):
    out = tmp_path / "out"
    _eval(out, "straight", 1)
    _eval(out, "bc-wide-x4", 3)  # 3 of 4 flights per row: 75%, the rule's line
    _eval(out, "dagger-x4-it2", 3)  # 75%: under the 80% that makes it a candidate
    _losses(out / "bc-wide-x4-s0", {100: 0.02, 12000: 0.0050, 24000: 0.0053})
    _flights(out / "dagger-x4-s0-r1", (0.75, 0.5))
    _scenes(out, "dagger-x4-60", seen_wins=3, fresh_wins=1)
    _scenes(out, "dagger-x4-60-fenced", seen_wins=3, fresh_wins=2)
    forest = {"bc-wide-forest": {"0": 0.72, "1": 0.71}}
    row = {"episodes": 40, "success_rate": 0.5, "success_ci": [0.35, 0.65]}
    v19 = {f"{a} ({part})": {"rows": {r: row for r in ROW_ORDER}}
           for a in ("straight", "shipped") for part in ("seen", "fresh")}  # fmt: skip
    v33 = {f"fenced ({part})": {"rows": {r: row for r in ROW_ORDER}} for part in ("seen", "fresh")}
    docs = reference_docs(tmp_path, probe_v15={"heldout_by_seed": forest}, probe_v19={"arms": v19},
                          probe_v33={"arms": v33})  # fmt: skip
    text = probe_v34.write_probe(out, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["bc-wide-x4"].endswith("| 75% |")
    assert "`bc-wide-x4` seed 0: 75% held-out; it passes the 75% set before the run." in text
    assert "`dagger-x4-it2` seed 0: 75% held-out; it misses the 80% set before the run." in text
    assert "new training scenes: 75%, 50% (the shipped policy's round 1: 83%, 54%)." in text
    assert table["dagger-x4-60 (seen)"].endswith("| 75% |")  # the first 20 scenes
    assert table["dagger-x4-60 (fresh)"].endswith("| 25% |")
    assert table["shipped (fresh)"].endswith("| 50% |")
    assert table["dagger-x4-60-fenced (fresh)"].endswith("| 50% |")
    assert table["shipped-fenced (fresh)"].endswith("| 50% |")  # probe v33's fenced arm
    assert "on the fresh scenes: `dagger-x4-60` 25%, the shipped policy 50%; fenced, 50% " \
        "against 50%." in text  # fmt: skip
    assert "`dagger-x4-60` flies 25% and 25%: it does not replace the shipped policy." in text
    assert "best 0.0050 at step 12000" in text and "6000-step BC: 0.0064 (probe v10)" in text
    assert "- `bc-taut-wide` (probe v10, 200 flights, 6000 steps): seed 0 69%, seed 1 62%" in text
    assert "- `bc-wide-forest` (probe v15, 300 flights, 6000 steps): seed 0 72%, seed 1 71%" in text
    # study v5's committed records are the same-scene references
    assert "- study v5 `bc` (200 flights, 6000 steps): seed 0 55%, seed 1 62%, seed 2 52%" in text
    assert "- study v5 `shipped` (the shipped policy): seed 0 77%" in text
    data = json.loads((docs / "probe_v34.json").read_text())
    assert data["heldout"] == {"bc-wide-x4": 0.75, "dagger-x4-it2": 0.75}
    assert data["rules"] == [0.75, 0.8] and data["ships"] is False
    _eval(out, "bc-wide-x4", 2, seed=1)  # a second seed does not change seed 0's verdict
    assert "seed 0: 75% held-out; it passes" in probe_v34.write_probe(out, docs, SCALE).read_text()


def test_the_first_run_sits_beside_this_runs_bc(tmp_path):
    out = tmp_path / "out"
    _eval(out, "straight", 1)
    _eval(out, "bc-wide-x4", 3)  # this run: 75%
    row = {"episodes": 20, "success_rate": 0.8, "success_ci": [0.58, 0.92]}
    loss = {"best_val_loss": 0.0032, "best_step": 8400}
    first = {"arms": {"bc-wide-x4": {"rows": {r: row for r in ROW_ORDER}}}, "heldout": 0.8,
             "frames": 62902, "losses": {"bc-wide-x4": loss}}  # fmt: skip
    _scenes(out, "dagger-x4-60", seen_wins=3, fresh_wins=4)  # every fresh flight succeeds
    v19 = {f"{a} ({part})": {"rows": {r: row for r in ROW_ORDER}}
           for a in ("straight", "shipped") for part in ("seen", "fresh")}  # fmt: skip
    docs = reference_docs(tmp_path, probe_v34_run1=first, probe_v19={"arms": v19})
    text = probe_v34.write_probe(out, docs, SCALE).read_text()
    table = [line.split(" | ")[0][2:] for line in text.splitlines() if line[:2] == "| "]
    assert table[1:4] == ["straight", "bc-wide-x4", "bc-wide-x4 (first run)"]
    (again,) = [line for line in text.splitlines() if line.startswith("| bc-wide-x4 (first")]
    assert again.endswith("| 80% |")
    assert "cut off after its BC: 80% held-out against this run's 75%" in text
    assert "62902 demo frames against" in text and "best 0.0032 at step 8400" in text
    assert "`dagger-x4-60` flies 100% and 100%: it replaces the shipped policy." in text
    assert json.loads((docs / "probe_v34.json").read_text())["ships"] is True
