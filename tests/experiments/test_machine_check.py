"""machine_check: study v6's arms flown again and compared episode by episode with the study's
records. The evaluations are recorded, not run."""

import json

from experiments import machine_check, study


def _episode(index, success=True, steps=80, length=17.5):
    return {"row": "train/columns", "index": index, "success": success, "collision": not success,
            "out_of_bounds": False, "timeout": False, "steps": steps, "path_length": length,
            "return": 30.0}  # fmt: skip


def test_compare_counts_identical_records_outcomes_steps_and_the_largest_difference():
    theirs = {(e["row"], e["index"]): e for e in map(_episode, range(4))}
    ours = dict(theirs)
    ours[("train/columns", 1)] = _episode(1, length=17.5 + 0.25)  # same flight, moved a little
    ours[("train/columns", 2)] = _episode(2, steps=81)
    ours[("train/columns", 3)] = _episode(3, success=False)
    ours[("train/columns", 0)] = {**theirs[("train/columns", 0)], "failure": None}  # a new field
    got = machine_check.compare(ours, theirs)
    assert got == {"episodes": 4, "identical": 1, "same_outcome": 3, "same_steps": 3,
                   "max_abs_diff": 0.25}  # fmt: skip


def test_it_flies_the_studys_arms_at_the_studys_scale(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(machine_check, "evaluate", lambda out, arm, seed, policy, suites, s, w: (
        calls.append((arm, seed, policy, suites, s))))  # fmt: skip
    machine_check.run(tmp_path)
    assert [c[:3] for c in calls] == [("straight", 0, "straight"), ("expert", 0, "expert"),
                                      ("shipped", 0, str(study.SHIPPED))]  # fmt: skip
    assert {(c[3], c[4]) for c in calls} == {(study.SUITES, study.SCALES["v6"])}


def _recorded(tmp_path, monkeypatch):
    """Study records and this machine's evaluations: `shipped` flew one episode 0.5 m
    longer; returns (out, docs)."""
    out, theirs, docs = tmp_path / "out", tmp_path / "study", tmp_path / "docs"
    docs.mkdir()
    monkeypatch.setattr(machine_check, "STUDY_EVAL", theirs)
    for arm in machine_check.ARMS:
        for suite in study.SUITES:
            old = [_episode(k) for k in range(2)]
            new = [_episode(0), _episode(1, length=18.0)] if arm == "shipped" else old
            (theirs / f"{arm}-0").mkdir(parents=True, exist_ok=True)
            (theirs / f"{arm}-0" / f"{suite}.json").write_text(json.dumps({"episodes": old}))
            where = out / "eval" / f"{arm}-0" / suite
            where.mkdir(parents=True)
            (where / "results.json").write_text(json.dumps({"episodes": new}))
    return out, docs


def test_report_tables_each_arm_and_suite(tmp_path, monkeypatch):
    out, docs = _recorded(tmp_path, monkeypatch)
    text = machine_check.report(out, docs).read_text()
    assert "| straight | heldout | 2 | 2 | 2 | 2 | 0 |" in text
    assert "| shipped | train | 2 | 1 | 2 | 2 | 0.5 |" in text
    assert "15 of 18 episodes identical, 18 with the same outcome" in text
    data = json.loads((docs / "machine_check.json").read_text())
    assert data["identical"] == 15 and data["table"]["shipped"]["train"]["max_abs_diff"] == 0.5


def test_report_keeps_the_totals_of_other_cpus_and_replaces_this_ones(tmp_path, monkeypatch):
    out, docs = _recorded(tmp_path, monkeypatch)
    avx512 = {"model": "AMD EPYC", "features": ["avx2", "avx512f", "avx512_bf16"]}
    avx2 = {"model": "AMD EPYC", "features": ["avx2"]}
    monkeypatch.setattr(machine_check, "cpu", lambda: avx512)
    machine_check.report(out, docs)
    monkeypatch.setattr(machine_check, "cpu", lambda: avx2)
    machine_check.report(out, docs)
    text = machine_check.report(out, docs).read_text()  # the same CPU again replaces its run
    assert "This machine: AMD EPYC, with avx2 of" in text
    assert text.count("| AMD EPYC | avx2, avx512f, avx512_bf16 | ") == 3  # one row per arm
    assert "| AMD EPYC | avx2, avx512f, avx512_bf16 | shipped | 6 | 3 | 6 |" in text
    assert "| AMD EPYC | avx2 | " not in text
    data = json.loads((docs / "machine_check.json").read_text())
    assert data["cpu"] == avx2 and [m["cpu"] for m in data["earlier"]] == [avx512]
    assert data["earlier"][0]["identical"] == 15
