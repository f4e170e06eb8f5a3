"""Shipping a chained run: the card's lineage follows `init` back to the first run, and a
DAgger run's training data is its last aggregate, not the dataset it started from."""

import json

from experiments.ship_model import lineage, training_data


def _run(path, config):
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps(config))
    return path


def test_lineage_and_training_data_of_chained_dagger_rounds(tmp_path):
    dagger = {"iterations": 2, "episodes": 30, "fallback_step": 1.0, "velocity_gain": 0.0}
    bc = _run(tmp_path / "bc", {"kind": "bc", "dataset": str(tmp_path / "demos")})
    r1 = _run(
        tmp_path / "r1",
        {"kind": "dagger", "init": str(bc), "dataset": str(tmp_path / "demos"), "dagger": dagger},
    )
    r2 = _run(
        tmp_path / "r2",
        {
            "kind": "dagger",
            "init": str(r1),
            "dataset": str(r1 / "iter-2" / "aggregate"),
            "dagger": {**dagger, "iterations": 3, "fallback_step": 2.0},
        },
    )
    chain = lineage(r2)
    assert [s["run"] for s in chain] == ["bc", "r1", "r2"]
    assert [s["kind"] for s in chain] == ["bc", "dagger", "dagger"]
    assert chain[2]["iterations"] == 3 and chain[2]["fallback_step"] == 2.0
    assert chain[2]["velocity_gain"] == 0.0 and "iterations" not in chain[0]
    assert training_data(r2, json.loads((r2 / "config.json").read_text())) == (
        r2 / "iter-3" / "aggregate"
    )
    assert training_data(bc, {"kind": "bc", "dataset": str(tmp_path / "demos")}) == (
        tmp_path / "demos"
    )


def test_lineage_of_a_run_that_went_on_from_a_shipped_model(tmp_path):
    shipped = _run(tmp_path / "models" / "m", {"kind": "dagger", "network": {}})
    recorded = [{"run": "bc-s0", "kind": "bc"}, {"run": "r1", "kind": "dagger"}]
    (shipped / "provenance.json").write_text(json.dumps({"lineage": recorded}))
    dagger = {"iterations": 2, "episodes": 30, "fallback_step": 1.0, "velocity_gain": 0.0}
    r2 = _run(
        tmp_path / "r2",
        {"kind": "dagger", "init": str(shipped), "dataset": str(tmp_path / "demos"),
         "dagger": dagger},
    )  # fmt: skip
    assert [s["run"] for s in lineage(r2)] == ["bc-s0", "r1", "r2"]
