"""A study's records: finished units go into the store, and come back into a fresh out/."""

import json

from experiments import records, study

SUITES = ("train", "heldout")


def _eval(out, arm, seed, suite, wins=1):
    where = out / "eval" / f"{arm}-{seed}" / suite
    where.mkdir(parents=True)
    (where / "results.json").write_text(json.dumps({"episodes": [{"success": True}] * wins}))


def test_a_unit_is_kept_only_once_all_its_evaluations_finished(tmp_path):
    out, store = tmp_path / "out", tmp_path / "store"
    unit = (("bc", 0, SUITES), ("dagger-it2", 0, ("heldout",)))
    _eval(out, "bc", 0, "train")
    _eval(out, "dagger-it2", 0, "heldout")
    assert not records.evaluated(out, unit)
    assert not records.keep(out, store, unit, runs=("dagger-s0-r1",))
    assert not store.exists()
    _eval(out, "bc", 0, "heldout", wins=3)
    (out / "dagger-s0-r1").mkdir()
    (out / "dagger-s0-r1" / "metrics.jsonl").write_text('{"iteration": 1}\n')
    (out / "compute.jsonl").write_text(json.dumps({"command": "eval", "seconds": 6}) + "\n")
    assert records.keep(out, store, unit, runs=("dagger-s0-r1", "ours-s0"))  # ours: no run
    assert sorted(str(p.relative_to(store)) for p in store.rglob("*") if p.is_file()) == [
        "compute.jsonl", "eval/bc-0/heldout.json", "eval/bc-0/train.json",
        "eval/dagger-it2-0/heldout.json", "runs/dagger-s0-r1/metrics.jsonl"]  # fmt: skip


def test_restore_fills_a_fresh_out_and_keeps_what_is_there(tmp_path):
    out, store = tmp_path / "out", tmp_path / "store"
    _eval(out, "bc", 0, "train")
    _eval(out, "bc", 0, "heldout", wins=3)
    row = {"command": "pretrain", "seconds": 60, "args": ["pretrain", "--out", "x"]}
    (out / "compute.jsonl").write_text(json.dumps(row) + "\n")
    assert records.keep(out, store, (("bc", 0, SUITES),))
    fresh = tmp_path / "fresh"
    assert records.restore(store, fresh) == 3  # two evaluations and the compute log
    assert records.evaluated(fresh, (("bc", 0, SUITES),))
    got = json.loads((fresh / "eval" / "bc-0" / "heldout" / "results.json").read_text())
    assert len(got["episodes"]) == 3
    # the compute still counts, but names no command that `study.toolkit` would skip
    assert json.loads((fresh / "compute.jsonl").read_text()) == {**row, "restored": True}
    assert study.finished(fresh) == set() and study.finished(out) == {tuple(row["args"])}
    assert records.restore(store, fresh) == 0  # nothing overwritten
    assert records.keep(fresh, store, (("bc", 0, SUITES),))  # kept again: the args stay
    assert json.loads((store / "compute.jsonl").read_text()) == row  # as it was logged
    assert records.restore(tmp_path / "none", tmp_path / "empty") == 0
