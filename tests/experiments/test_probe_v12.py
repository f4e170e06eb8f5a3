"""Probe v12: three DAgger chains go on from the shipped policy: the study's rounds 2-3
(the control), round 1's recipe twice on `cylinders`, and on `columns` then `cylinders`.
The `toolkit` calls are recorded, not run."""

import json

from experiments import probe_v12, study
from tests.experiments.test_probe_v5 import SCALE, _flag
from tests.experiments.test_results import _eval, _flights


def test_both_chains_go_on_from_the_shipped_policy_round_by_round(tmp_path, monkeypatch):
    calls, evals = [], []
    monkeypatch.setattr(study, "toolkit", lambda out, *args: calls.append(args))
    monkeypatch.setattr(probe_v12, "toolkit", lambda out, *args: calls.append(args))

    def evaluate(out, arm, seed, policy, suites, s, workers):
        evals.append((arm, policy, suites))

    monkeypatch.setattr(probe_v12, "evaluate", evaluate)
    out = tmp_path / "out"
    probe_v12.run_probe(out, SCALE, workers=1)
    daggers = [c for c in calls if c[0] == "dagger"]
    # Round by round across the chains; a chain's earlier round is asked for again (the
    # study's resume check skips it, as it finished with the same arguments).
    outs = [_flag(c, "--out") for c in daggers]
    small, mix, grow = (str(out / f"{c}-s0-r{{}}") for c in probe_v12.CHAINS)
    assert outs == [small.format(2), mix.format(2), grow.format(2),
                    small.format(2), small.format(3), mix.format(2), mix.format(3)]  # fmt: skip
    runs = {_flag(c, "--out"): c for c in daggers}
    for chain in (small, mix, grow):
        second = runs[chain.format(2)]
        assert _flag(second, "--init") == str(study.SHIPPED)
        assert _flag(second, "--dataset") == str(out / "demos-wide")
        assert _flag(second, "--seed") == "10"  # probe v11's round 2 seed: the same scenes
    for chain in (small, mix):
        third = runs[chain.format(3)]
        assert _flag(third, "--init") == chain.format(2)
        assert _flag(third, "--dataset") == chain.format(2) + "/iter-2/aggregate"
        assert _flag(third, "--seed") == "20"
    families = [_flag(runs[c.format(r)], "--family") for c in (small, mix) for r in (2, 3)]
    assert families == ["cylinders", "cylinders", "columns", "cylinders"]
    assert _flag(runs[grow.format(2)], "--family") == "cylinders"
    for c in daggers:  # relabelled by the wide expert
        assert (_flag(c, "--iterations"), _flag(c, "--expert-margin")) == ("2", "0.35")
        assert _flag(c, "--velocity-gain") == "0.0"
    for run in (small, mix):  # round 1's recipe
        steps = {(_flag(runs[run.format(r)], "--fallback-step"), _flag(runs[run.format(r)],
                 "--steps")) for r in (2, 3)}  # fmt: skip
        assert steps == {("1.0", "1000")}
    # The control is the study's own round 2, with the same arguments.
    n = len(calls)
    control = study.dagger_rounds(out, study.SHIPPED, out / "demos-wide",
                                  probe_v12.chain_scale(SCALE, study.Scale().rounds[1:2]), 0,
                                  ["--workers", "1"], name="dagger-grow", first=2)  # fmt: skip
    assert control == out / "dagger-grow-s0-r2"
    assert calls[n:] == [runs[grow.format(2)]]
    # The ensemble of the three chains' ends, chosen before any was evaluated.
    ensemble = [c for c in calls if c[0] == "ensemble"]
    ends = [small.format(3), mix.format(3), grow.format(2)]
    assert ensemble == [("ensemble", *ends, "--out", str(out / "ensemble-ends"))]
    suites = study.SUITES
    assert evals == [
        ("straight", "straight", suites),
        ("shipped", str(study.SHIPPED), suites),
        ("dagger-small-it4", small.format(2), suites),
        ("dagger-small-mix-it4", mix.format(2), suites),
        ("dagger-grow", grow.format(2), ("heldout",)),
        ("dagger-small", small.format(3), suites),
        ("dagger-small-mix", mix.format(3), suites),
        ("ensemble-ends", str(out / "ensemble-ends"), suites),
    ]


def test_the_probe_writes_each_chains_curve_beside_probe_v11s(tmp_path):
    for arm, wins in (("straight", 1), ("shipped", 3), ("dagger-small-it4", 4),
                      ("dagger-small", 2), ("dagger-small-mix-it4", 2),
                      ("ensemble-ends", 3), ("dagger-small-mix", 1),
                      ("dagger-grow", 4)):  # fmt: skip
        _eval(tmp_path, arm, wins)
    _flights(tmp_path / "dagger-small-s0-r2", (0.5, 0.75))
    _flights(tmp_path / "dagger-small-s0-r3", (1.0, 0.25))
    docs = tmp_path / "docs"
    docs.mkdir()
    v11 = {
        "curve": {"0": 0.69, "2": 0.77, "4": 0.73, "6": 0.69},
        "learner_success": {"0": {"1": [0.83, 0.54], "2": [0.74, 0.66], "3": [0.69, 0.74]}},
    }
    (docs / "probe_v11.json").write_text(json.dumps(v11))
    text = probe_v12.write_probe(tmp_path, docs, SCALE).read_text()
    table = {line.split(" | ")[0][2:]: line for line in text.splitlines() if line[:2] == "| "}
    assert table["dagger-small-it4"].endswith("| 100% |")
    assert "dagger-grow-it4" not in table  # not evaluated
    assert table["ensemble-ends"].endswith("| 75% |")
    assert "- iteration 2: 75% (77%)" in text and "- iteration 4: 100% (73%)" in text
    assert "- iteration 6: 50% (69%)" in text
    assert "- iteration 0" not in text  # the chains start at the shipped policy
    assert "`dagger-small`'s learner-flight success per iteration on new training scenes: " \
        "50%, 75%, 100%, 25%" in text  # fmt: skip
    assert "`dagger-small-mix`'s learner-flight" not in text
    assert "(probe v11's seed 0, rounds 2-3 on `cylinders`: 74%, 66%, 69%, 74%)" in text
    data = json.loads((docs / "probe_v12.json").read_text())
    assert data["curves"]["dagger-small"] == {"2": 0.75, "4": 1.0, "6": 0.5}
    assert data["curves"]["dagger-small-mix"] == {"2": 0.75, "4": 0.5, "6": 0.25}
    assert data["curves"]["dagger-grow"] == {"2": 0.75, "4": 1.0}  # one round
    assert "`ensemble-ends` flies 75% of held-out scenes (mean of rows); its members alone: " \
        "`dagger-small` 50%, `dagger-small-mix` 25%, `dagger-grow` 100%." in text  # fmt: skip
