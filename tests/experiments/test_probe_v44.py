"""Probe v44: `bc-more`'s recipe trained under bf16 autocast against probe v40's fp32 runs on
the fresh scenes, and pretrain's speed in both precisions side by side. The `toolkit` calls
and evaluations are recorded, not run."""

import json

import pytest

from experiments import probe_v44, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v19 import _eval
from tests.experiments.test_probe_v42 import bc_more_docs
from toolkit.agents.checkpoint import append_metrics


def test_speed_runs_alternate_precisions_then_each_seed_trains_the_recipe_in_bf16(
    tmp_path, monkeypatch
):  # fmt: skip
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append((out, args)))
    monkeypatch.setattr(probe_v44, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        evals.append((arm, seed, policy, s.eval_episodes))))  # fmt: skip
    base, out = tmp_path / "study", tmp_path / "out"
    monkeypatch.setattr(probe_v44, "STUDY_OUT", base)
    probe_v44.run_probe(out, SCALE, workers=1, seeds=(0, 2))
    bcs = [a for _, a in calls if a[0] == "pretrain"]
    assert {_flag(a, "--dataset") for a in bcs} == {str(base / "demos")}
    speed, train = bcs[:4], bcs[4:]
    got = [(_flag(a, "--out"), _flag(a, "--precision"), _flag(a, "--steps")) for a in speed]
    assert got == [
        (str(out / f"speed-{p}-{r}"), p, "400") for r in range(2) for p in ("fp32", "bf16")
    ]
    assert [_flag(a, "--out") for a in train] == [
        str(out / "bc-bf16-sK-s0"), str(out / "bc-bf16-s0"), str(out / "bc-bf16-sK-s2"),
        str(out / "bc-bf16-s2")]  # fmt: skip
    assert {_flag(a, "--precision") for a in train} == {"bf16"}
    # The study's BC (its steps, rate and schedule), then bc-more's 8000 steps from it.
    assert [(_flag(a, "--steps"), _flag(a, "--lr")) for a in train[::2]] == [
        (str(SCALE.bc_steps), str(SCALE.bc_lr))
    ] * 2
    assert [_flag(a, "--init") for a in train[1::2]] == [str(out / "bc-bf16-sK-s0"),
                                                         str(out / "bc-bf16-sK-s2")]  # fmt: skip
    assert {(_flag(a, "--steps"), _flag(a, "--keep"), _flag(a, "--lr")) for a in train[1::2]} == {
        ("8000", "last", "0.0002")}  # fmt: skip
    assert evals == [("bc-bf16", 0, str(out / "bc-bf16-s0"), 60),
                     ("bc-bf16", 2, str(out / "bc-bf16-s2"), 60)]  # fmt: skip


def _runs(out, stops):
    """Speed runs (fp32 at 100 samples/s, bf16 at 170, each with a slow warm-up window) and
    each seed's BC stopping at `stops[seed]`."""
    for precision, rate in (("fp32", 100.0), ("bf16", 170.0)):
        for rep in range(2):
            run = out / f"speed-{precision}-{rep}"
            run.mkdir(parents=True)
            for step, r in ((100, 10.0), (200, rate), (300, rate)):
                append_metrics(run, {"step": step, "samples_per_s": r})
    for seed, stop in stops.items():
        run = out / f"bc-bf16-sK-s{seed}"
        run.mkdir(parents=True)
        for step in (100, stop):
            append_metrics(run, {"step": step, "train_loss": 0.1})


@pytest.mark.parametrize(
    ("fresh", "ok"),
    [((30, 30, 30), True), ((29, 30, 30), True), ((29, 29, 29), False), ((27, 32, 32), False)],
)
def test_the_rule_speed_and_early_stops(tmp_path, monkeypatch, fresh, ok):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"  # bc-more: 75% fresh on every seed
    for seed, wins in enumerate(fresh):
        _eval(out, "bc-bf16", 16, wins, seed=seed)
    _runs(out, {0: 11000, 1: 12000, 2: 9000})
    text = probe_v44.write_probe(out, docs, SCALE).read_text()
    data = json.loads((docs / "probe_v44.json").read_text())
    # 1 of 40 is 2.5 points: one seed down 2.5 averages 0.8, every seed down 2.5 fails; a seed
    # 7.5 points down fails even with the others up.
    assert data["verdict"]["bf16_ok"] is ok
    assert ("so `auto` keeps picking bf16." in text) is ok
    assert ("so `auto` should train in fp32." in text) is not ok
    assert data["samples_per_s"] == {"fp32": 100.0, "bf16": 170.0}  # warm-ups left out
    assert "fp32 100 samples/s, bf16 170: 1.70x." in text
    assert data["early_stop_step"] == {"0": 11000, "1": 12000, "2": 9000}
    assert f"| 0 | {fresh[0] / 40:.0%} | 75% | 11000 |" in text


def test_a_part_run_is_not_decided(tmp_path):
    docs, out = bc_more_docs(tmp_path), tmp_path / "out"
    _eval(out, "bc-bf16", 16, 30, seed=0)
    _runs(out, {0: 11000})
    text = probe_v44.write_probe(out, docs, SCALE).read_text()
    assert "bf16 passes (not all seeds have run)." in text
    assert "| 1 | – | 75% | – |" in text
