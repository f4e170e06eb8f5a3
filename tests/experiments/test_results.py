"""The study's results writer on hand-made evaluations: pooling, the straight-line mark,
a DAgger curve that counts iterations on across rounds, fine-tuning's dip and compute."""

import json

import numpy as np
import pytest

from experiments.results import (
    ROW_ORDER,
    crash_approaches,
    crash_labels,
    exit_faces,
    goal_misses,
    left_bounds,
    ours_targets,
    pool,
    pool_summaries,
    rule_line,
    seed_verdict,
    write_results,
)
from experiments.study import Round, Scale

SCALE = Scale(rounds=(Round(2, 1.0, 10), Round(1, 2.0, 10)), seeds=(0,))
# Successes out of 4 episodes per row, per arm (and per curve stage).
WINS = {"straight": 2, "expert": 4, "bc": 1, "dagger": 3, "dagger-it2": 2, "ours": 3, "shipped": 2}
# Held-out success during fine-tuning: starts at 0.6, dips to 0.4, recovers.
FINETUNE = [(0, 0.6), (1000, 0.4), (2000, 0.7)]


def _eval(out, arm, wins, seed=0):
    for suite, rows in (("train", ROW_ORDER[:1]), ("heldout", ROW_ORDER[1:6]),
                        ("moved-start", ROW_ORDER[6:])):  # fmt: skip
        where = out / "eval" / f"{arm}-{seed}" / suite
        where.mkdir(parents=True)
        episodes = [
            {"row": row, "success": k < wins, "collision": k >= wins}
            for row in rows
            for k in range(4)
        ]
        (where / "results.json").write_text(json.dumps({"episodes": episodes}))


def _flights(run, rates):
    """A DAgger round's metrics.jsonl with these learner-flight success rates."""
    run.mkdir(parents=True)
    rows = [{"iteration": i, "learner_success": x} for i, x in enumerate(rates, start=1)]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


@pytest.fixture
def study(tmp_path):
    out = tmp_path / "out"
    for arm, wins in WINS.items():
        _eval(out, arm, wins)
    for k, n in ((1, 2), (2, 1)):
        run = out / f"dagger-s0-r{k}"
        run.mkdir(parents=True)
        rows = [
            {
                "iteration": i,
                "fallback_radius": i * k,
                "learner_success": 0.5,
                "aggregate_frames": 100 * i,
            }  # fmt: skip
            for i in range(1, n + 1)
        ]
        (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    ours = out / "ours-s0"
    ours.mkdir()
    rows = [{"step": step, "eval_success": v} for step, v in FINETUNE]
    rows.insert(1, {"step": 500, "episode": 0, "return": 1.0, "success": False, "length": 9})
    (ours / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    log = [{"command": "eval", "out": "a", "seconds": 60}, {"command": "eval", "out": "b",
           "seconds": 30}, {"command": "pretrain", "out": "c", "seconds": 120}]  # fmt: skip
    (out / "compute.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    docs = tmp_path / "docs"
    write_results(out, docs, SCALE)
    return docs


def test_pooled_rates_and_curve(study):
    results = json.loads((study / "results.json").read_text())
    pooled = results["pooled"]
    assert set(pooled) == {"straight", "expert", "bc", "dagger", "ours", "shipped"}
    for arm in pooled:
        assert [r["success_rate"] for r in pooled[arm]["rows"].values()] == [WINS[arm] / 4] * 7
    # 0 is BC, 2 the end of round 1 (its own eval), 3 the dagger arm.
    assert results["dagger_heldout_curve"] == {"0": 0.25, "2": 0.5, "3": 0.75}
    # Round 2's iteration 1 is iteration 3 of the whole run.
    assert [r["iteration"] for r in results["dagger"]["dagger-s0"]] == [1, 2, 3]
    assert (study / "figures" / "dagger_curve.png").stat().st_size > 0


def test_title_and_pointer_to_earlier_studies(study, tmp_path):
    assert (study / "results.md").read_text().startswith("# Results study v3\n")
    again = tmp_path / "again"
    write_results(tmp_path / "out", again, SCALE, "Results study v4", see_also="See v3.")
    lines = (again / "results.md").read_text().splitlines()
    assert lines[0] == "# Results study v4"
    scale = next(i for i, line in enumerate(lines) if line.startswith("2-core CPU"))
    assert lines[scale + 1 : scale + 4] == ["", "See v3.", ""]
    assert json.loads((again / "results.json").read_text())["in_progress"] == ""


def test_a_study_written_part_way_says_so(study, tmp_path):
    again = tmp_path / "again"
    todo = "In progress; evaluated so far: `bc` 1 of 3 seeds."
    write_results(tmp_path / "out", again, SCALE, "Results study v6", progress=todo,
                  command="make results", probes=False)  # fmt: skip
    text = (again / "results.md").read_text()
    lines = text.splitlines()
    assert lines[:3] == ["# Results study v6 (in progress)", "", todo]
    assert lines[4].startswith("Written by `python -m experiments.study` (`make results`)")
    assert "## Probes" not in text and "## Probes" in (study / "results.md").read_text()
    assert json.loads((again / "results.json").read_text())["in_progress"] == todo


def test_an_earlier_study_keeps_its_own_files(study, tmp_path):
    """A study written under another stem and figures folder leaves results.md alone and
    links its own figures."""
    docs = tmp_path / "docs"
    before = (docs / "results.md").read_text()
    write_results(tmp_path / "out", docs, SCALE, "Results study v4", stem="results-v4",
                  figures="v4")  # fmt: skip
    assert (docs / "results.md").read_text() == before
    text = (docs / "results-v4.md").read_text()
    assert json.loads((docs / "results-v4.json").read_text())["pooled"].keys() == {
        "straight", "expert", "bc", "dagger", "ours", "shipped"
    }  # fmt: skip
    for figure in ("dagger_curve", "finetune_dip", "success"):
        assert f"](figures/v4/{figure}.png)" in text
        assert (docs / "figures" / "v4" / f"{figure}.png").stat().st_size > 0


def test_rows_at_or_below_straight_are_marked(study):
    table = (study / "results.md").read_text()
    bc = next(line for line in table.splitlines() if line.startswith("| bc:"))
    dagger = next(line for line in table.splitlines() if line.startswith("| dagger:"))
    assert bc.count("*(≤ straight)*") == 7
    assert dagger.count("**") == 14 and "≤ straight" not in dagger
    shipped = next(line for line in table.splitlines() if line.startswith("| shipped:"))
    assert shipped.count("*(≤ straight)*") == 7  # level is not better


def test_finetune_dip_targets_and_compute(study):
    results = json.loads((study / "results.json").read_text())
    dip = results["finetune"]["ours-s0"]
    assert dip["start"] == 0.6 and dip["dip"] == pytest.approx(0.2)  # episode rows ignored
    assert [tuple(p) for p in dip["curve"]] == FINETUNE
    assert results["compute_minutes"] == {"eval": 1.5, "pretrain": 2.0}
    table = (study / "results.md").read_text()
    # ours ties dagger's IQM (met), and dips 20 points (missed).
    assert "- met: `ours` >= dagger's held-out IQM" in table
    assert "- **missed**: `ours` no fine-tuning evaluation > 5 points below" in table
    assert "largest dip 20 points" in table
    assert (study / "figures" / "finetune_dip.png").stat().st_size > 0


def test_a_dip_of_one_scene_in_20_is_5_points_and_allowed():
    iqm = {"heldout_iqm": 0.7}
    lines = ours_targets(iqm, iqm, {"ours-s0": {"dip": 15 / 20 - 14 / 20}})  # 0.0500...04
    assert lines[1].startswith("- met: `ours` no fine-tuning evaluation > 5 points")
    lines = ours_targets(iqm, iqm, {"ours-s0": {"dip": 15 / 20 - 13 / 20}})
    assert lines[1].startswith("- **missed**: `ours` no fine-tuning")


def test_ablations_pool_the_seeds_both_ran_and_chains_are_timed(tmp_path):
    out, docs = tmp_path / "out", tmp_path / "docs"
    for arm, wins in (("straight", 2), ("bc", 1), ("dagger", 3)):
        _eval(out, arm, wins)
    _eval(out, "dagger", 1, seed=1)  # no nogru seed 1: left out of the comparison
    _eval(out, "nogru", 2)
    _eval(out, "depth", 4, seed=1)  # against dagger seed 1 only
    log = [
        {"command": "pretrain", "out": "out/study/nogru-bc-s0", "seconds": 60},
        {"command": "dagger", "out": "out/study/nogru-s0-r1", "seconds": 120},
        {"command": "eval", "out": "out/study/eval/nogru-0/train", "seconds": 30},
        {"command": "eval", "out": "out/study/eval/dagger-0/train", "seconds": 600},
        {"command": "dagger", "out": "out/study/nogru-s1-r3", "seconds": 90},
        {"command": "collect", "out": "out/study/demos-depth-columns", "seconds": 600},
    ]
    (out / "compute.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    write_results(out, docs, SCALE)
    results = json.loads((docs / "results.json").read_text())
    nogru, depth = results["ablations"]["nogru"], results["ablations"]["depth"]
    assert nogru["reference"] == "dagger" and nogru["seeds"] == [0]
    assert nogru["ref"]["rows"]["heldout/boxes"]["success_rate"] == 0.75  # seed 0's dagger
    assert nogru["arm"]["rows"]["heldout/boxes"]["success_rate"] == 0.5
    assert depth["seeds"] == [1] and depth["ref"]["rows"]["heldout/walls"]["success_rate"] == 0.25
    assert "bc-narrow" not in results["ablations"]  # never evaluated
    # per seed, and nothing of dagger's or the depth collect's
    assert results["chain_minutes"] == {"nogru": {"0": 3.5, "1": 1.5}}
    table = (docs / "results.md").read_text()
    assert "| nogru | 0 | 50% |" in table and "| dagger | 0 | 75% |" in table
    assert "| depth | 1 | 100% |" in table and "| dagger | 1 | 25% |" in table
    assert "nogru 4 min" in table


def test_out_of_bounds_is_read_from_eval_or_told_by_a_crash_that_kept_its_clearance():
    base = {"row": "heldout/walls", "success": False, "collision": True}
    eps = [
        {**base, "out_of_bounds": True, "min_clearance": -0.1},  # eval's own word wins
        {**base, "out_of_bounds": False, "min_clearance": 0.5},
        {**base, "min_clearance": 0.6},  # written before eval recorded it: out
        {**base, "min_clearance": -0.04},  # an obstacle hit
        {**base, "success": True, "collision": False, "min_clearance": 0.3},
    ]
    assert [left_bounds(e) for e in eps] == [True, False, True, False, False]
    assert pool([eps])["rows"]["heldout/walls"]["out_of_bounds_rate"] == 0.4


def test_exit_faces_names_the_bound_nearest_each_out_of_bounds_flights_end(tmp_path):
    from toolkit.eval.suites import suite_rows

    walls = suite_rows("heldout", 2)["heldout/walls"]
    lo, hi = np.asarray(walls[0].bounds_min), np.asarray(walls[0].bounds_max)
    mid = (lo + hi) / 2
    up = [mid[0], mid[1], hi[2] + 0.01]  # through the ceiling
    side = [mid[0], lo[1] - 0.02, mid[2]]
    where = tmp_path / "eval" / "arm-0" / "heldout"
    where.mkdir(parents=True)
    episodes = [
        {"row": "heldout/walls", "index": 0, "success": False, "collision": True,
         "out_of_bounds": True},
        {"row": "heldout/walls", "index": 1, "success": False, "collision": True,
         "out_of_bounds": True},
        {"row": "heldout/boxes", "index": 0, "success": False, "collision": True,
         "out_of_bounds": False},  # into an obstacle: not counted
    ]  # fmt: skip
    (where / "results.json").write_text(json.dumps({"episodes": episodes}))
    paths = {"heldout/walls#0": [mid.tolist(), up], "heldout/walls#1": [mid.tolist(), side]}
    (where / "trajectories.json").write_text(json.dumps(paths))
    assert walls[1].bounds_min[1] == lo[1]  # the suite's walls share their bounds
    assert exit_faces(tmp_path, "arm") == {"heldout/walls": {"ceiling": 1, "sides": 1}}
    assert exit_faces(tmp_path, "other") == {}


def test_goal_misses_give_each_far_end_exits_offset_where_it_came_closest(tmp_path):
    from toolkit.eval.suites import suite_rows

    (scene,) = suite_rows("heldout", 1)["heldout/spheres"]
    goal, hi = np.asarray(scene.goal_position), np.asarray(scene.bounds_max)
    near = goal + [0.0, 1.4, -0.2]  # 1.4 m to +y of the goal's centre: a miss
    past = [hi[0] + 0.01, near[1] + 0.1, near[2]]  # then out of the far end
    where = tmp_path / "eval" / "arm-0" / "heldout"
    where.mkdir(parents=True)
    episodes = [
        {"row": "heldout/spheres", "index": 0, "success": False, "collision": True,
         "out_of_bounds": True},
    ]  # fmt: skip
    (where / "results.json").write_text(json.dumps({"episodes": episodes}))
    path = [(goal - [6.0, 0.0, 0.0]).tolist(), near.tolist(), past]
    (where / "trajectories.json").write_text(json.dumps({"heldout/spheres#0": path}))
    np.testing.assert_allclose(goal_misses(tmp_path, "arm"), [[1.4, -0.2]], atol=1e-9)
    (where / "trajectories.json").write_text(
        json.dumps({"heldout/spheres#0": path[:2] + [[near[0], hi[1] + 0.01, near[2]]]})
    )
    assert goal_misses(tmp_path, "arm").shape == (0, 2)  # out of a side: not a goal miss


def crash_path(scene, degrees: float) -> list[list[float]]:
    """12 steps at 10 Hz: one to start, then 1 s `degrees` off the goal's direction, 2 m."""
    start = np.asarray(scene.start_position)
    to_goal = np.asarray(scene.goal_position) - start
    to_goal /= np.linalg.norm(to_goal)
    side = np.cross(to_goal, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    turn = np.cos(np.radians(degrees)) * to_goal + np.sin(np.radians(degrees)) * side
    first = start + 0.1 * to_goal
    return [start.tolist()] + [(first + 0.2 * k * turn).tolist() for k in range(11)]


def write_crashes(where, paths: list) -> None:
    """An eval of the train row whose flights crash into obstacles along `paths`, and a
    last one that left the volume."""
    where.mkdir(parents=True, exist_ok=True)
    episodes = [{"row": "train/columns", "index": k, "success": False, "collision": True,
                 "out_of_bounds": k == len(paths)} for k in range(len(paths) + 1)]  # fmt: skip
    (where / "results.json").write_text(json.dumps({"episodes": episodes}))
    named = {f"train/columns#{k}": p for k, p in enumerate([*paths, paths[0][:2]])}
    (where / "trajectories.json").write_text(json.dumps(named))


def test_crash_approaches_give_the_last_seconds_heading_and_speed(tmp_path):
    from toolkit.eval.suites import suite_rows

    (scene,) = suite_rows("train", 1)["train/columns"]
    write_crashes(tmp_path / "eval" / "arm-0" / "train", [crash_path(scene, 30)])
    np.testing.assert_allclose(crash_approaches(tmp_path, "arm", "train/columns"),
                               [[30.0, 2.0]], atol=1e-6)  # fmt: skip
    assert crash_approaches(tmp_path, "arm", "heldout/walls").shape == (0, 2)


def test_crash_labels_split_the_last_seconds_commands_along_and_across_the_goal(tmp_path):
    from toolkit.eval.suites import suite_rows

    (scene,) = suite_rows("train", 1)["train/columns"]
    path = crash_path(scene, 0)  # straight at the goal
    where = tmp_path / "eval" / "arm-0" / "train"
    write_crashes(where, [path])
    assert crash_labels(tmp_path, "arm", "train/columns").shape == (0, 4)  # no labels.json
    to_goal = np.subtract(scene.goal_position, scene.start_position)[:2]
    to_goal /= np.linalg.norm(to_goal)
    across = np.array([-to_goal[1], to_goal[0]])
    steps = len(path) - 1
    early = [[0.0, 0.0, 0.0]] * (steps - 10)  # before the last second: not counted
    flown = early + [[*(0.6 * to_goal), 0.1]] * 10
    expert = early + [[*(0.2 * to_goal - 0.7 * across), 0.0]] * 10
    (where / "labels.json").write_text(
        json.dumps({"train/columns#0": {"actions": flown, "expert": expert}})
    )
    np.testing.assert_allclose(crash_labels(tmp_path, "arm", "train/columns"),
                               [[0.6, 0.0, 0.2, 0.7]], atol=1e-9)  # fmt: skip


def test_a_seed_verdict_needs_two_seeds_the_pooled_gain_and_every_planned_seed():
    mean = {"bc": {0: 0.8, 1: 0.8, 2: 0.8}, "new": {0: 0.9, 1: 0.85, 2: 0.7}}
    rows = {f"heldout/{r}": {"success_rate": 0.0} for r in ("boxes", "walls")}

    def pooled(base: float, new: float, n: int) -> dict:
        return {f"{a} ({n} seeds)": {"rows": {r: {"success_rate": x} for r in rows}}
                for a, x in (("bc", base), ("new", new))}  # fmt: skip

    v = seed_verdict(mean, pooled(0.8, 0.84, 3), "new", "bc", [0, 1, 2], (0, 1, 2), 0.03)
    assert v["wins"] == 2 and v["gain"] == pytest.approx(0.04) and v["adopt"]
    v = seed_verdict(mean, pooled(0.8, 0.82, 3), "new", "bc", [0, 1, 2], (0, 1, 2), 0.03)
    assert not v["adopt"]  # two wins, too little gain
    v = seed_verdict(mean, pooled(0.8, 0.875, 2), "new", "bc", [0, 1], (0, 1, 2), 0.03)
    assert v["wins"] == 2 and not v["adopt"]  # a seed still to run
    assert seed_verdict({"bc": {0: 0.8}, "new": {1: 0.9}}, {}, "new", "bc", [1], (1,), 0) is None


@pytest.mark.parametrize(
    ("wins", "seeds", "outcome"),
    [
        (1, [0, 1, 2], "x is not adopted."),
        (0, [0, 1], "x is not adopted: with 1 seed left, two wins are out of reach."),
        (1, [0, 1], "x is not decided yet: not all seeds have run."),  # seed 2 could be a win
        (0, [0], "x is not decided yet: not all seeds have run."),
    ],
)
def test_rule_line_decides_a_part_run_once_two_wins_are_out_of_reach(wins, seeds, outcome):
    verdict = {"wins": wins, "gain": -0.01, "adopt": False}
    line = rule_line(verdict, "arm", "`base`", seeds, (0, 1, 2), 0.03, "x")
    assert line.endswith(f"-1.0 points pooled: {outcome}")


def test_pooling_seed_summaries_is_pooling_their_episodes():
    rng = np.random.default_rng(0)

    def seed(n):  # n flights per row, some crashing
        return [
            {"row": row, "success": bool(ok), "collision": not ok}
            for row in ROW_ORDER
            for ok in rng.random(n) < 0.7
        ]

    a, b = seed(5), seed(8)  # seeds of unequal size weigh by their flights
    whole, parts = pool([a, b]), pool_summaries([pool([a]), pool([b])])
    assert parts["seeds"] == whole["seeds"] == 2
    assert parts["rows"].keys() == whole["rows"].keys() == set(ROW_ORDER)
    for row, want in whole["rows"].items():
        for key, x in want.items():
            assert parts["rows"][row][key] == pytest.approx(x), (row, key)
    assert parts["heldout_iqm"] == pytest.approx(whole["heldout_iqm"])
    assert parts["heldout_iqm_ci"] == pytest.approx(whole["heldout_iqm_ci"])
