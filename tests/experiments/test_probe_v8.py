"""Probe v8: study v3's DAgger rounds, unchanged, from probe v7's 6000-step BC runs. The
`toolkit` calls are recorded, not run."""

import json

from experiments import probe_v7, probe_v8, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v6 import _swap
from tests.experiments.test_results import _eval


def _record(monkeypatch, tmp_path) -> tuple[list, list]:
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v8, "evaluate", lambda out, arm, seed, p, suites, *_: evals.append(
        (arm, p, suites)))  # fmt: skip
    probe_v8.run_probe(tmp_path, SCALE, workers=1)
    return calls, evals


def test_dagger_starts_from_probe_v7s_bc_with_the_studys_rounds(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch, tmp_path)
    # The BC runs are probe v7's own calls, so a shared run directory skips them.
    v7 = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: v7.append(args))
    monkeypatch.setattr(probe_v7, "evaluate", lambda *_: None)
    probe_v7.run_probe(tmp_path, SCALE, workers=1)
    pretrains = [c for c in calls if c[0] == "pretrain"]
    assert [_flag(c, "--out").rsplit("/", 1)[1] for c in pretrains] == [
        "bc-long-s0",
        "bc-vel-long-s0",
    ]
    assert all(c in v7 for c in pretrains) and all(_flag(c, "--steps") == "6000" for c in pretrains)
    # Each chain is the study's rounds from its BC, relabelling with the BC's velocity gain.
    daggers = [c for c in calls if c[0] == "dagger"]
    expected = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: expected.append(args))
    w = ["--workers", "1"]
    free = tmp_path / "demos-free-columns-cylinders"
    study.dagger_rounds(tmp_path, tmp_path / "bc-long-s0", free, SCALE, 0, w, name="dagger-long")
    assert daggers[: len(SCALE.rounds)] == expected
    vel = [_swap(_swap(c, "dagger-vel-long", "dagger-long"), "bc-vel-long", "bc-long")
           for c in daggers[len(SCALE.rounds):]]  # fmt: skip
    vel = [_swap(c, "demos-columns", "demos-free-columns") for c in vel]
    assert [_flag(c, "--velocity-gain") for c in vel] == ["0.5"] * len(SCALE.rounds)
    assert [_swap(c, "0.5", "0.0") for c in vel] == expected
    # The fine-tune starts from the velocity-free chain's last round, under its own names.
    warm, tune = (c for c in calls if c[0] in ("warmstart", "finetune"))
    last = str(tmp_path / f"dagger-long-s0-r{len(SCALE.rounds)}")
    assert _flag(warm, "--init") == last and _flag(warm, "--dataset") == str(free)
    assert _flag(tune, "--init") == _flag(warm, "--out") == str(tmp_path / "long-warmstart-s0")
    assert _flag(tune, "--out") == str(tmp_path / "long-ours-s0")
    arms = [a for a, *_ in evals]
    assert arms == [*probe_v8.ARMS[:5], "dagger-long-it2", *probe_v8.ARMS[5:]]
    assert evals[5][1:] == (str(tmp_path / "dagger-long-s0-r1"), ("heldout",))


def test_the_probe_table_curve_and_fine_tune_lines(tmp_path):
    for arm, wins in (("straight", 1), ("bc-long", 3), ("dagger-long-it2", 2), ("dagger-long", 4)):
        _eval(tmp_path, arm, wins)
    run = tmp_path / "long-ours-s0"
    run.mkdir()
    rows = [{"step": 0, "eval_success": 0.5}, {"step": 1000, "eval_success": 0.25}]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    text = probe_v8.write_probe(tmp_path, tmp_path, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert set(table) == {"arm", "straight", "bc-long", "dagger-long"}  # it2 is not an arm
    assert "- iteration 0: 75%" in text and "- iteration 2: 50%" in text
    assert "- iteration 3: 100%" in text
    assert "(env step, rate): 0 50%, 1000 25%" in text
    data = json.loads((tmp_path / "probe_v8.json").read_text())
    assert data["curve"] == {"0": 0.75, "2": 0.5, "3": 1.0}
