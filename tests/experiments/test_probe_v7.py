"""Probe v7: each BC arm is the shipped kind of BC (velocity-term labels, the study's BC
recipe) with one thing changed: the training family, the steps, the labels or the rate
schedule. The `toolkit` calls are recorded, not run."""

from experiments import probe_v7, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_probe_v6 import _swap
from tests.experiments.test_results import _eval


def _record(monkeypatch, tmp_path) -> tuple[list, list]:
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v7, "evaluate", lambda out, arm, seed, p, *_: evals.append(
        (arm, p)))  # fmt: skip
    probe_v7.run_probe(tmp_path, SCALE, workers=1)
    return calls, evals


def test_each_arm_changes_one_thing(tmp_path, monkeypatch):
    calls, evals = _record(monkeypatch, tmp_path)
    pretrains = {_flag(c, "--out").rsplit("/", 1)[1]: c for c in calls if c[0] == "pretrain"}
    base = pretrains["bc-vel-s0"]
    rebuilt = []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: rebuilt.append(args))
    study.pretrain(tmp_path, tmp_path / "bc-vel-s0", tmp_path / "demos-columns-cylinders",
                   SCALE, 0)  # fmt: skip
    assert rebuilt == [base]  # the study's BC recipe

    def as_base(arm: str, *swaps: tuple[str, str]) -> tuple:
        call = _swap(pretrains[f"{arm}-s0"], f"/{arm}-s0", "/bc-vel-s0")
        for old, new in swaps:
            call = _swap(call, old, new)
        return call

    assert as_base("bc-forest-vel", ("columns-forest", "columns-cylinders")) == base
    assert as_base("bc-vel-long", ("6000", str(SCALE.bc_steps))) == base
    assert as_base("bc-vel-constant", ("constant", "cosine")) == base
    long_free = as_base("bc-long", ("demos-free", "demos"))
    assert long_free == as_base("bc-vel-long")
    # The velocity-free demos fly the same scenes, under their own names.
    # (Each arm asks again for its demos; `toolkit` runs a finished command once.)
    collects = list(dict.fromkeys(c for c in calls if c[0] == "collect"))
    assert [_flag(c, "--velocity-gain") for c in collects] == ["0.5"] * 3 + ["0.0"] * 2
    free = [_swap(_swap(c, "demos-free", "demos"), "0.0", "0.5") for c in collects[3:]]
    assert free == [collects[0], collects[2]]
    assert [_flag(c, "--family") for c in collects[:3]] == ["columns", "forest", "cylinders"]
    assert [a for a, _ in evals] == list(probe_v7.ARMS)
    assert evals[1][1] == str(study.SHIPPED)


def test_the_probe_table_and_per_seed_means(tmp_path):
    for arm, wins in (("straight", 2), ("shipped", 3), ("bc-forest-vel", 4)):
        _eval(tmp_path, arm, wins)
    text = probe_v7.write_probe(tmp_path, tmp_path, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert set(table) == {"arm", "straight", "shipped", "bc-forest-vel"}  # the arms that ran
    assert table["bc-forest-vel"].endswith("| 100% |") and "straight" not in table["shipped"]
    run = tmp_path / "bc-vel-s0"
    run.mkdir()
    (run / "metrics.jsonl").write_text(
        '{"step": 100, "train_loss": 0.5, "val_loss": 0.25}\n'
        '{"step": 200, "train_loss": 0.125, "val_loss": 0.0625}\n'
    )
    text = probe_v7.write_probe(tmp_path, tmp_path, SCALE).read_text()
    assert "- bc-vel: step 200, 0.1250, 0.0625" in text  # the last step's losses
