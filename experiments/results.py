"""docs/results.md and docs/results.json from the results study's evaluations.

Every arm faces the same scenes (the suites' fixed seeds). Success is pooled over seeds
with a Wilson 95% interval; the IQM is over seeds x held-out rows (rliable, bootstrap CI).
A learned arm's row is marked when it does not beat `straight` there: on that row it has
not learned to avoid obstacles.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from toolkit.agents.checkpoint import read_metrics
from toolkit.eval.metrics import exit_face, iqm_with_ci, left_bounds, wilson_interval
from toolkit.eval.report import bar_chart, rate_cell
from toolkit.utils.plotting import line_plot

ARMS = {
    "straight": "obstacle-blind straight line",
    "expert": "OMPL expert (plan follower)",
    "bc": "BC (consistent velocity-free expert, DART, widened cylinders)",
    "dagger": "BC + DAgger",
    "ours": "BC + DAgger + critic warm-start + DDPG fine-tune",
    "fenced": "`dagger` inside `toolkit fence` (0.5 m, 1/s): it cannot leave the flight volume",
    "shipped": "the policy in models/ when the study ran (v5: probe v11's; v6: probe v34's)",
    "bc-narrow": "ablation: BC on as many upright `columns` flights, no widened family",
    "scratch": "the paper's DDPG from random initialisation, fine-tuning's env steps",
    "nogru": "ablation: BC + DAgger as `dagger`, frames as channels, no GRU",
    "depth": "ablation: BC + DAgger as `dagger`, inverse-depth frames instead of gray",
}
LEARNED = ("bc", "dagger", "ours", "fenced", "shipped", "bc-narrow", "scratch", "nogru", "depth")
# Each ablation against the arm it changes one thing of, on the seeds both ran.
ABLATIONS = {"bc-narrow": "bc", "nogru": "dagger", "depth": "dagger"}
ROW_ORDER = ["train/columns", "heldout/boxes", "heldout/spheres", "heldout/capsules",
             "heldout/walls", "heldout/mixed", "moved-start"]  # fmt: skip
IQM_REPS = 2000  # bootstrap resamples behind each pooled IQM's interval (rliable's default)


def _arm_evals(out: Path, arm: str) -> dict[int, list[Path]]:
    """Seed -> the arm's suite evaluations' results.json files."""
    seeds = {}
    # "dagger-0", not "dagger-it1-0": an arm's seeds are its name and a number.
    for run in (out / "eval").glob(f"{arm}-*"):
        if run.name[len(arm) + 1 :].isdigit():
            seeds[int(run.name[len(arm) + 1 :])] = sorted(run.glob("*/results.json"))
    return dict(sorted(seeds.items()))


def episodes_by_seed(out: Path, arm: str) -> dict[int, list[dict]]:
    """Seed -> every episode row of the arm's three suite evaluations."""
    seeds = {}
    for seed, files in _arm_evals(out, arm).items():
        rows = [e for f in files for e in json.loads(f.read_text())["episodes"]]
        if rows:
            seeds[seed] = rows
    return seeds


def _flights(out: Path, arm: str, keep):
    """(episode, scene, path, eval directory) for each of the arm's flights (all seeds)
    with keep(episode)."""
    from toolkit.eval.suites import suite_rows

    for f in (f for files in _arm_evals(out, arm).values() for f in files):
        kept = [e for e in json.loads(f.read_text())["episodes"] if keep(e)]
        if not kept:
            continue
        paths = json.loads((f.parent / "trajectories.json").read_text())
        scenes = suite_rows(f.parent.name, 1 + max(e["index"] for e in kept))
        for e in kept:
            path = np.asarray(paths[f"{e['row']}#{e['index']}"])
            yield e, scenes[e["row"]][e["index"]], path, f.parent


def _left_flights(out: Path, arm: str):
    """(episode, scene, path, face) for each of the arm's flights (all seeds) that left the
    flight volume, through the face that `toolkit eval` names from its last position."""
    for e, scene, path, _ in _flights(out, arm, left_bounds):
        yield e, scene, path, exit_face(path[-1], scene.bounds_min, scene.bounds_max)


def crash_approaches(out: Path, arm: str, row: str, fps: int = 10) -> np.ndarray:
    """(N, 2): for each of the arm's crashes into an obstacle on `row` (all seeds), the
    angle in degrees between its last second's flight and the direction to the goal then,
    and its mean speed (m/s) over that second. A small angle and a low speed: it braked,
    flying at the goal, where a dodge was called for."""
    rows = []
    for _, scene, path, _ in _flights(out, arm, _obstacle_crash(row)):
        if len(path) <= fps:
            continue
        ahead = path[-1] - path[-1 - fps]
        to_goal = np.asarray(scene.goal_position) - path[-1 - fps]
        cos = ahead @ to_goal / max(np.linalg.norm(ahead) * np.linalg.norm(to_goal), 1e-9)
        rows.append((np.degrees(np.arccos(np.clip(cos, -1, 1))), np.linalg.norm(ahead)))
    return np.array(rows).reshape(-1, 2)


def crash_labels(out: Path, arm: str, row: str, fps: int = 10) -> np.ndarray:
    """(N, 4): for each of the arm's crashes into an obstacle on `row` (all seeds) in an
    evaluation with `--expert-labels`, the mean over its last second of the flown command's
    forward and sideways parts (toward the goal and across it, in units of top speed),
    then the same of the expert's labels."""
    rows, files = [], {}
    for e, scene, path, where in _flights(out, arm, _obstacle_crash(row)):
        if where not in files:
            f = where / "labels.json"
            files[where] = json.loads(f.read_text()) if f.exists() else {}
        pair = files[where].get(f"{e['row']}#{e['index']}")
        if pair is None:
            continue
        to_goal = np.asarray(scene.goal_position)[:2] - path[:-1][-fps:, :2]
        ahead = to_goal / np.linalg.norm(to_goal, axis=1, keepdims=True)
        parts = []
        for cmd in (pair["actions"], pair["expert"]):
            xy = np.asarray(cmd)[-fps:, :2]
            forward = np.sum(xy * ahead, axis=1)
            side = np.linalg.norm(xy - forward[:, None] * ahead, axis=1)
            parts += [forward.mean(), side.mean()]
        rows.append(parts)
    return np.array(rows).reshape(-1, 4)


def _obstacle_crash(row: str):
    return lambda e: e["row"] == row and e["collision"] and not left_bounds(e)


def exit_faces(out: Path, arm: str) -> dict[str, dict[str, int]]:
    """Row -> bound -> how many of the arm's flights (all seeds) left the flight volume
    through it."""
    counts: dict[str, dict[str, int]] = {}
    for e, _, _, face in _left_flights(out, arm):
        row = counts.setdefault(e["row"], {})
        row[face] = row.get(face, 0) + 1
    return counts


def goal_misses(out: Path, arm: str) -> np.ndarray:
    """(N, 2): for each of the arm's flights that left through the far end, its (y, z)
    offset from the goal's centre where it came closest to the goal."""
    rows = []
    for _, scene, path, face in _left_flights(out, arm):
        if face == "far end":
            gap = path - np.asarray(scene.goal_position)
            rows.append(gap[np.argmin(np.linalg.norm(gap, axis=1)), 1:])
    return np.array(rows).reshape(-1, 2)


def _episodes(out: Path, arm: str) -> list[list[dict]]:
    return list(episodes_by_seed(out, arm).values())


def heldout_by_seed(out: Path, arm: str) -> dict[int, float]:
    """Seed -> the arm's held-out mean of rows on that seed."""
    return {k: _heldout_mean(pool([v])) for k, v in episodes_by_seed(out, arm).items()}


def ablations(out: Path) -> dict[str, dict]:
    """Each ablation and its reference arm pooled over the seeds both have."""
    found = {}
    for arm, reference in ABLATIONS.items():
        a, ref = episodes_by_seed(out, arm), episodes_by_seed(out, reference)
        seeds = sorted(set(a) & set(ref))
        if seeds:
            found[arm] = {
                "reference": reference,
                "seeds": seeds,
                "arm": pool([a[s] for s in seeds]),
                "ref": pool([ref[s] for s in seeds]),
            }
    return found


def _heldout_mean(p: dict) -> float:
    return heldout_mean(p["rows"])


def heldout_mean(rows: dict[str, dict]) -> float:
    """The mean over held-out rows of their success rates."""
    held = [r for r in ROW_ORDER if r.startswith("heldout/")]
    return float(np.mean([rows[r]["success_rate"] for r in held if r in rows]))


def pool_arms(arms: dict[str, dict[int, list[dict]]], seeds: list[int]) -> dict[str, dict]:
    """Name "NAME (N seeds)" -> each arm pooled over those of `seeds` it ran (arms that ran none
    are left out)."""
    return {
        f"{name} ({len(seeds)} seeds)": pool([arm[k] for k in seeds if k in arm])
        for name, arm in arms.items()
        if any(k in arm for k in seeds)
    }


def seed_table(arms: dict[str, dict[int, list[dict]]], seeds: list[int]):
    """Arm -> seed -> held-out mean of rows (the seeds each arm ran), and that as a
    markdown table, one row per seed ("–" where an arm has not run it)."""
    mean = {
        name: {k: heldout_mean(pool([arm[k]])["rows"]) for k in seeds if k in arm}
        for name, arm in arms.items()
    }
    lines = ["| seed | " + " | ".join(mean) + " |", "|---" * (1 + len(mean)) + "|"]
    for k in seeds:
        cells = [f"{100 * mean[n][k]:.0f}%" if k in mean[n] else "–" for n in mean]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    return mean, lines


def with_column(table: list[str], name: str, by_seed: dict[str, float], seeds: list[int]):
    """`seed_table`'s lines with one more column: held-out means read back from a probe's
    JSON (seed as a string -> mean), "–" where it lacks a seed."""
    cells = [f" {100 * by_seed[str(k)]:.0f}% |" if str(k) in by_seed else " – |" for k in seeds]
    rows = [row + cell for row, cell in zip(table[2:], cells, strict=True)]
    return [table[0] + f" {name} |", table[1] + "---|", *rows]


def seed_verdict(
    mean: dict, pooled: dict, arm: str, base: str, seeds: list[int], planned: tuple[int, ...],
    gain_at: float,
) -> dict | None:  # fmt: skip
    """The probes' rule: `arm` beats `base` on the held-out mean on at least two seeds and by
    at least `gain_at` pooled (`pool_arms`' names), adopted once all `planned` seeds ran.
    {"wins", "gain", "adopt"}, or None while `base` lacks one of `seeds`."""
    if not seeds or not all(k in mean[base] for k in seeds):
        return None
    wins = sum(mean[arm][k] > mean[base][k] for k in seeds)
    n = len(seeds)
    gain = heldout_mean(pooled[f"{arm} ({n} seeds)"]["rows"]) - heldout_mean(
        pooled[f"{base} ({n} seeds)"]["rows"]
    )
    return {
        "wins": wins,
        "gain": gain,
        "adopt": n == len(planned) and wins >= 2 and gain >= gain_at,
    }


def rule_line(
    verdict: dict, arm: str, base: str, seeds: list[int], planned: tuple[int, ...],
    gain_at: float, what: str, when: str = "the run", yes: str = "is worth adopting.",
    no: str = "is not adopted.", undecided: str = "is not decided yet: not all seeds have run.",
) -> str:  # fmt: skip
    """`seed_verdict`'s rule and outcome as a sentence: "The rule set before WHEN: ...: WHAT
    YES|NO|UNDECIDED" (`base` as the text names it, such as "study v6's `bc`"). A part run
    is decided when the seeds left cannot bring two wins."""
    left = len(planned) - len(seeds)
    if verdict["adopt"]:
        outcome = yes
    elif left == 0:
        outcome = no
    elif verdict["wins"] + left < 2:
        seeds_left = "1 seed" if left == 1 else f"{left} seeds"
        outcome = f"{no.removesuffix('.')}: with {seeds_left} left, two wins are out of reach."
    else:
        outcome = undecided
    return (
        f"The rule set before {when}: `{arm}` beats {base} on the held-out mean on at least "
        f"two of the {len(planned)} seeds and by at least {100 * gain_at:.0f} points pooled. "
        f"It wins on {verdict['wins']} of {len(seeds)} seeds, {100 * verdict['gain']:+.1f} "
        f"points pooled: {what} {outcome}"
    )


def with_minutes(out: Path, lines: list[str], data: dict) -> None:
    """The probe's compute, from out/compute.jsonl, into `data` and (if any) `lines`."""
    data["minutes"] = compute_spent(out)
    if data["minutes"]:
        lines += ["", minutes_line(data["minutes"], "Wall-clock minutes on 2 cores")]


def pool(seeds: list[list[dict]]) -> dict:
    rows = {}
    for name in ROW_ORDER:
        eps = [e for s in seeds for e in s if e["row"] == name]
        if not eps:
            continue
        k, n = sum(e["success"] for e in eps), len(eps)
        rows[name] = {
            "episodes": n,
            "success_rate": k / n,
            "success_ci": list(wilson_interval(k, n)),
            "collision_rate": float(np.mean([e["collision"] for e in eps])),
            "out_of_bounds_rate": float(np.mean([left_bounds(e) for e in eps])),
        }
    held = [r for r in ROW_ORDER if r.startswith("heldout/") and r in rows]
    scores = [[np.mean([e["success"] for e in s if e["row"] == r]) for r in held] for s in seeds]
    return _with_iqm(rows, scores)


def pool_summaries(seeds: list[dict]) -> dict:
    """`pool` over seeds whose episodes are gone, from each seed's own `pool` result (a probe
    resumed on a machine without the earlier seeds' out/, from its docs' records)."""
    rows = {}
    for name in ROW_ORDER:
        got = [s["rows"][name] for s in seeds if name in s["rows"]]
        if not got:
            continue
        n = sum(r["episodes"] for r in got)
        mean = {key: sum(r[key] * r["episodes"] for r in got) / n
                for key in ("success_rate", "collision_rate", "out_of_bounds_rate")}  # fmt: skip
        k = round(mean["success_rate"] * n)
        rows[name] = {"episodes": n, "success_rate": k / n,
                      "success_ci": list(wilson_interval(k, n)),
                      "collision_rate": mean["collision_rate"],
                      "out_of_bounds_rate": mean["out_of_bounds_rate"]}  # fmt: skip
    held = [r for r in ROW_ORDER if r.startswith("heldout/") and r in rows]
    return _with_iqm(rows, [[s["rows"][r]["success_rate"] for r in held] for s in seeds])


def _with_iqm(rows: dict, scores: list[list[float]]) -> dict:
    """Pooled rows with the held-out IQM over seeds x held-out rows (`scores`)."""
    scores = np.array(scores)
    iqm, ci = iqm_with_ci(scores, IQM_REPS) if scores.size else (float("nan"), (np.nan, np.nan))
    return {"rows": rows, "seeds": len(scores), "heldout_iqm": iqm, "heldout_iqm_ci": list(ci)}


def targets(dagger: dict, straight: dict) -> list[str]:
    """The issue's targets for the `dagger` arm, each with what was measured."""

    def rate(row: str) -> float:
        return dagger[row]["success_rate"]

    held = [r for r in ROW_ORDER if r.startswith("heldout/") and r in dagger]
    margins = {r: rate(r) - straight[r]["success_rate"] for r in dagger if r in straight}
    checks = [
        (">= 90% on train/columns", rate("train/columns") >= 0.9, _pct(rate("train/columns"))),
        (
            ">= 80% on every held-out row",
            all(rate(r) >= 0.8 for r in held),
            ", ".join(f"{r.split('/')[1]} {_pct(rate(r))}" for r in held),
        ),
        (">= 90% on moved-start", rate("moved-start") >= 0.9, _pct(rate("moved-start"))),
        (
            ">= 20 points above straight on every row",
            all(m >= 0.2 for m in margins.values()),
            ", ".join(f"{r} {100 * m:+.0f}" for r, m in margins.items()),
        ),
    ]
    return [f"- {'met' if ok else '**missed**'}: {name} ({got})" for name, ok, got in checks]


def fine_tune_dips(out: Path, seeds: tuple[int, ...], name: str = "ours") -> dict[str, dict]:
    """Per seed: held-out success at each evaluation during fine-tuning (run NAME-sSEED),
    and its largest drop below the starting level (the first evaluation, before any update)."""
    dips = {}
    for seed in seeds:
        rows = [r for r in read_metrics(out / f"{name}-s{seed}") if "eval_success" in r]
        if rows:
            curve = [(r["step"], r["eval_success"]) for r in rows]
            start = curve[0][1]
            dips[f"{name}-s{seed}"] = {
                "curve": curve,
                "start": start,
                "dip": max(0.0, start - min(v for _, v in curve)),
            }
    return dips


def dip_within(dip: float, limit: float = 0.05) -> bool:
    """Whether a fine-tuning dip is at most `limit`; rounded, since a one-in-20 dip,
    0.75 - 0.7, is 0.05000000000000004 in floats."""
    return round(dip, 9) <= limit


def ours_targets(ours: dict, dagger: dict, dips: dict) -> list[str]:
    """The issue's targets for `ours`: dagger's held-out IQM at least, and no evaluation
    during fine-tuning more than 5 points below where it started."""
    worst = max((d["dip"] for d in dips.values()), default=float("nan"))
    checks = [
        (
            ">= dagger's held-out IQM",
            ours["heldout_iqm"] >= dagger["heldout_iqm"],
            f"{_pct(ours['heldout_iqm'])} against {_pct(dagger['heldout_iqm'])}",
        ),
        (
            "no fine-tuning evaluation > 5 points below its start",
            dip_within(worst),
            f"largest dip {100 * worst:.0f} points",
        ),
    ]
    return [f"- {'met' if ok else '**missed**'}: `ours` {name} ({got})" for name, ok, got in checks]


def fine_tune_lines(docs: Path, dips: dict, s, start: str, what: str, name: str = "finetune_dip"):
    """What fine-tuning ran (`what` was fine-tuned), each run's evaluations on held-out
    boxes and largest dip, and their figure docs/figures/NAME.png (from `start`)."""
    lines = [
        f"`ours` fine-tunes {what} with DDPG for {s.finetune_env_steps}"
        f" env steps on `cylinders` (TD3+BC weight {s.finetune_bc_weight}, anchor to the"
        f" starting policy weight {s.finetune_anchor_weight}), evaluated on"
        f" {s.finetune_eval_episodes} held-out `boxes` scenes every"
        f" {s.finetune_eval_every} steps (the first before any update):",
        "",
    ]
    for run, d in dips.items():
        points = ", ".join(f"{step}: {_pct(v)}" for step, v in d["curve"])
        lines.append(f"- {run}: {points}; largest dip {100 * d['dip']:.0f} points")
    figure = line_plot(
        docs / "figures" / f"{name}.png",
        [
            ([step for step, _ in d["curve"]], [100 * v for _, v in d["curve"]], run)
            for run, d in dips.items()
        ],
        "env steps",
        "held-out boxes success (%)",
        f"Fine-tuning from {start}",
        ylim=(0, 100),
    )
    return [*lines, "", f"![fine-tuning]({figure.relative_to(docs)})"]


def compute_spent(out: Path, select: Callable[[dict], bool] | None = None) -> dict[str, float]:
    """Wall-clock minutes per kind of command, from the study's out/compute.jsonl; only the
    rows that `select` keeps, if given (probes that share a run directory)."""
    path = out / "compute.jsonl"
    if not path.exists():
        return {}
    minutes: dict[str, float] = {}
    for line in path.read_text().splitlines():
        row = json.loads(line)
        if select is not None and not select(row):
            continue
        minutes[row["command"]] = minutes.get(row["command"], 0.0) + row["seconds"] / 60
    return minutes


def chain_minutes(out: Path, arm: str) -> dict[str, float]:
    """Minutes per seed of the commands whose output is one of the arm's runs or
    evaluations (`nogru-bc-s0`, `nogru-s0-r1`, `eval/nogru-0/...`): a whole chain when the
    study logged all of it."""
    path = out / "compute.jsonl"
    rows = map(json.loads, path.read_text().splitlines()) if path.exists() else ()
    name = re.compile(rf"{re.escape(arm)}-(?:bc-)?s?(\d+)(?:-r\d+)?")
    minutes: dict[str, float] = {}
    for r in rows:
        parts = Path(r.get("out") or "").parts
        seed = next((m[1] for part in parts if (m := name.fullmatch(part))), None)
        if seed is not None:
            minutes[seed] = minutes.get(seed, 0.0) + r["seconds"] / 60
    return dict(sorted(minutes.items()))


def marked_cell(row: dict, straight: dict | None) -> str:
    """A learned arm's rate and interval: bold where it beats the straight line's row,
    marked where it does not (no mark without a straight row)."""
    text = rate_cell(row)
    if straight is None:
        return text
    return (
        f"**{text}**"
        if row["success_rate"] > straight["success_rate"]
        else f"{text} *(≤ straight)*"
    )


def probe_table(out: Path, arms: tuple[str, ...]) -> tuple[dict[str, dict], list[str]]:
    """A probe's arms pooled over their seeds, and their markdown table (`pooled_table`)."""
    pooled = {a: pool(list(episodes_by_seed(out, a).values())) for a in arms}
    pooled = {a: p for a, p in pooled.items() if p["rows"]}
    return pooled, pooled_table(pooled)


def pooled_table(pooled: dict[str, dict]) -> list[str]:
    """The markdown table of pooled arms with the held-out mean of rows; every arm is marked
    against the obstacle-blind line: the arm `straight`, or else the first."""
    base = "straight" if "straight" in pooled else next(iter(pooled))
    straight = pooled[base]["rows"]
    lines = [
        "| arm | " + " | ".join(ROW_ORDER) + " | held-out mean |",
        "|---|" + "---|" * (len(ROW_ORDER) + 1),
    ]
    for arm, p in pooled.items():
        cells = [
            marked_cell(p["rows"][r], None if arm == base else straight[r])
            if r in p["rows"]
            else ""
            for r in ROW_ORDER
        ]
        lines.append(f"| {arm} | " + " | ".join(cells) + f" | {100 * _heldout_mean(p):.0f}% |")
    return lines


def learner_success(out: Path, name: str, seed: int, rounds: int) -> dict[int, list[float]]:
    """DAgger round -> its learner flights' success per iteration, for the rounds run."""
    flights = {}
    for k in range(1, rounds + 1):
        run = out / f"{name}-s{seed}-r{k}"
        if (run / "metrics.jsonl").exists():
            flights[k] = [m["learner_success"] for m in read_metrics(run) if "learner_success" in m]
    return flights


def dagger_curve(
    out: Path, ends: list[int], start: str, arm: str, seed: int = 0
) -> dict[int, float]:
    """DAgger iteration -> `arm`'s held-out mean of rows on `seed`: its BC `start` (0), the
    rounds' `arm-itN` held-out evaluations at the round `ends`, then `arm` after the last."""
    *middle, last = ends
    curve = {}
    for n, name in [(0, start), *((n, f"{arm}-it{n}") for n in middle), (last, arm)]:
        held = heldout_by_seed(out, name).get(seed)
        if held is not None:
            curve[n] = held
    return curve


def final_losses(out: Path, runs: dict[str, str]) -> dict[str, dict]:
    """arm -> the last validation row (step, train_loss, val_loss) of its BC run's
    metrics.jsonl, for each arm in `runs` (arm -> run directory name) that has one."""
    losses = {}
    for arm, run in runs.items():
        rows = [m for m in read_metrics(out / run) if "val_loss" in m]
        if rows:
            losses[arm] = {k: rows[-1][k] for k in ("step", "train_loss", "val_loss")}
    return losses


def curve_lines(curve: dict[int, float], was: dict[str, float] | None = None) -> list[str]:
    """'- iteration N: X%' per point of a DAgger curve, with an earlier run's point at the
    same iteration in brackets where `was` (read back from JSON) has one."""
    was = was or {}
    return [
        f"- iteration {n}: {_pct(x)}" + (f" ({_pct(was[str(n)])})" if str(n) in was else "")
        for n, x in curve.items()
    ]


def flight_rates(rounds: dict) -> str:
    """'50%, 75%, ...': learner_success's rates, every iteration of every round in order."""
    return ", ".join(_pct(x) for v in rounds.values() for x in v)


def minutes_line(minutes: dict[str, float], what: str) -> str:
    """'what: eval 2.0, dagger 1.0; 3 in all.' from compute_spent's minutes."""
    spent = ", ".join(f"{k} {v:.1f}" for k, v in minutes.items())
    return f"{what}: {spent}; {sum(minutes.values()):.0f} in all."


def left_bounds_line(pooled: dict) -> str:
    """'K of N (walls K)': failed flights that left the bounds, of all failed flights."""
    rows = pooled["rows"]
    failed = round(sum((1 - v["success_rate"]) * v["episodes"] for v in rows.values()))
    left = {r: round(v["out_of_bounds_rate"] * v["episodes"]) for r, v in rows.items()}
    return f"{sum(left.values())} of {failed} (walls {left.get('heldout/walls', 0)})"


def read_json(path: Path) -> dict:
    """A JSON file's object, or {} where there is none (a probe not yet run)."""
    return json.loads(path.read_text()) if path.exists() else {}


def write_probe_docs(docs: Path, name: str, lines: list[str], data: dict) -> Path:
    """docs/NAME.json from `data` and docs/NAME.md from `lines`; returns the .md path."""
    (docs / f"{name}.json").write_text(json.dumps(data, indent=1, default=float))
    path = docs / f"{name}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _pct(x: float) -> str:
    return f"{100 * x:.0f}%"


def write_results(
    out: Path,
    docs: Path,
    scale,
    title: str = "Results study v3",
    note: str = "",
    see_also: str = "",
    stem: str = "results",
    figures: str = "",
    progress: str = "",
    command: str = "make results",
    probes: bool = True,
) -> Path:
    """docs/STEM.md and STEM.json from the study in `out`, its figures in
    docs/figures/FIGURES/; `note` qualifies the per-chain compute line, `see_also` follows
    the scale (a pointer to earlier studies), and `progress` (what is still to run) marks
    a study written part way. `command` writes it again; `probes` adds the probe list
    (written beside study v5, so its "this study" is v5)."""
    figs = Path("figures", figures)
    (docs / figs).mkdir(parents=True, exist_ok=True)
    pooled = {arm: pool(seeds) for arm in ARMS if (seeds := _episodes(out, arm))}
    straight = pooled["straight"]["rows"]
    lines = [
        f"# {title}" + (" (in progress)" if progress else ""),
        *(["", progress] if progress else []),
        "",
        f"Written by `python -m experiments.study` (`{command}`) from a real run on a",
        "2-core CPU, no GPU. Scale: "
        + ", ".join(f"{k}={v}" for k, v in asdict(scale).items() if k != "rounds")
        + "; DAgger rounds: "
        + "; ".join(
            f"{r.iterations} iterations at +{r.fallback_step:g} m fallback radius each,"
            f" {r.steps} updates"
            for r in scale.rounds
        )
        + ".",
        *(["", see_also] if see_also else []),
        "",
        "Success pooled over seeds (Wilson 95% interval). **Bold**: a learned arm beats the",
        "obstacle-blind straight line on that row; *(≤ straight)*: it does not, so on that row",
        "it has not learned to avoid obstacles. IQM: over seeds x held-out rows.",
        "",
        "| arm | seeds | " + " | ".join(ROW_ORDER) + " | held-out IQM |",
        "|---|---|" + "---|" * len(ROW_ORDER) + "---|",
    ]
    for arm, p in pooled.items():
        label = ARMS[arm]
        cells = []
        for row in ROW_ORDER:
            r = p["rows"].get(row)
            if r is None:
                cells.append("-")
                continue
            cells.append(marked_cell(r, straight.get(row) if arm in LEARNED else None))
        lo, hi = p["heldout_iqm_ci"]
        iqm = f"{_pct(p['heldout_iqm'])} [{100 * lo:.0f}, {100 * hi:.0f}]"
        lines.append(f"| {arm}: {label} | {p['seeds']} | " + " | ".join(cells) + f" | {iqm} |")
    curves = {}
    for seed in scale.seeds:
        # One seed's rounds read as one run: iterations count on across rounds.
        rows, n = [], 0
        for k, r in enumerate(scale.rounds, start=1):
            for row in read_metrics(out / f"dagger-s{seed}-r{k}"):
                rows.append({**row, "iteration": n + row["iteration"]})
            n += r.iterations
        curves[f"dagger-s{seed}"] = rows
    # Iteration 0 is BC, the last the dagger arm; the ends of the rounds between.
    ends = scale.round_ends()
    stages = {0: pooled["bc"], ends[-1]: pooled["dagger"]}
    for n in ends[:-1]:
        stages[n] = pool(_episodes(out, f"dagger-it{n}"))
    held = [r for r in ROW_ORDER if r.startswith("heldout/")]
    curve = {
        i: _heldout_mean(p) for i, p in sorted(stages.items()) if all(r in p["rows"] for r in held)
    }
    figure = line_plot(
        docs / figs / "dagger_curve.png",
        [(list(curve), [100 * c for c in curve.values()], "held-out success (mean of rows)")],
        "DAgger iteration (0 = BC)",
        "success (%)",
        "DAgger, pooled over seeds",
        hline=(100 * _heldout_mean(pooled["straight"]), "straight"),
        ylim=(0, 100),
    )
    lines += ["", "## Targets", "", *targets(pooled["dagger"]["rows"], straight)]
    dips = fine_tune_dips(out, scale.seeds)
    if "ours" in pooled:
        lines += ours_targets(pooled["ours"], pooled["dagger"], dips)
    if "fenced" in pooled:  # the same policies inside the fence, against the same targets
        lines += ["", "The `fenced` arm:", "", *targets(pooled["fenced"]["rows"], straight)]
    lines += ["", "## DAgger iterations", ""]
    lines.append(
        "Held-out success (mean of the five rows, pooled over seeds) at the end of each DAgger"
        " round, 0 being BC: " + ", ".join(f"{i}: {_pct(c)}" for i, c in curve.items()) + "."
    )
    lines += ["", f"![DAgger curve]({figure.relative_to(docs)})", ""]
    for name, rows in curves.items():
        for r in rows:
            lines.append(
                f"- {name} iteration {r['iteration']}: fallback radius {r['fallback_radius']} m, "
                f"training-flight success {_pct(r['learner_success'])}, "
                f"{r['aggregate_frames']} frames aggregated"
            )
    if dips:
        lines += ["", "## Fine-tuning", ""]
        what = "each seed's dagger policy"
        lines += fine_tune_lines(
            docs, dips, scale, "the dagger policy", what, str(Path(figures, "finetune_dip"))
        )
    found = ablations(out)
    if found:
        lines += ["", "## Ablations", ""]
        lines.append(
            "Each ablation beside the arm it changes one thing of, pooled over the seeds both"
            " ran (held-out: mean of the five rows):"
        )
        lines += ["", "| ablation | seeds | " + " | ".join(ROW_ORDER) + " | held-out mean |"]
        lines.append("|---|---|" + "---|" * len(ROW_ORDER) + "---|")
        for arm, d in found.items():
            for name, p in ((arm, d["arm"]), (d["reference"], d["ref"])):
                cells = [_pct(p["rows"][r]["success_rate"]) if r in p["rows"] else "-"
                         for r in ROW_ORDER]  # fmt: skip
                seeds = ", ".join(map(str, d["seeds"]))
                lines.append(
                    f"| {name} | {seeds} | " + " | ".join(cells) + f" | {_pct(_heldout_mean(p))} |"
                )
    minutes = compute_spent(out)
    chains = {arm: m for arm in ("nogru", "depth") if (m := chain_minutes(out, arm))}
    if minutes:
        lines += ["", "## Compute", ""]
        lines.append(
            "Wall-clock minutes on the 2-core CPU per kind of command, summed over the commands"
            " this study's `out/compute.jsonl` logged (a resumed command's calls all count): "
            + ", ".join(f"{k} {v:.1f}" for k, v in minutes.items())
            + f"; {sum(minutes.values()):.0f} in all."
        )
    if chains:
        lines.append("")
        lines.append(
            "One whole BC + DAgger chain and its evaluations per seed, every call logged: "
            + "; ".join(
                f"{arm} " + ", ".join(f"{m:.0f} min (seed {s})" for s, m in per_seed.items())
                for arm, per_seed in chains.items()
            )
            + (f" ({note})." if note else ".")
        )
    evals = [(arm, {"suites": p["rows"]}) for arm, p in pooled.items()]
    chart = bar_chart(evals, docs / figs / "success.png")
    lines += ["", f"![success per row]({chart.relative_to(docs)})", ""]
    lines += PROBES if probes else []
    (docs / f"{stem}.json").write_text(
        json.dumps(
            {
                "scale": asdict(scale),
                "in_progress": progress,
                "pooled": pooled,
                "dagger": curves,
                "dagger_heldout_curve": curve,
                "finetune": dips,
                "compute_minutes": minutes,
                "chain_minutes": chains,
                "ablations": found,
            },
            indent=2,
        )
    )
    path = docs / f"{stem}.md"
    path.write_text("\n".join(lines) + "\n")
    return path


# The probe list, written beside study v5 (its "this study" is v5's).
PROBES = [
    "## Probes",
    "",
    "- [`probe_v35.md`](probe_v35.md): probe v34's recipe, unchanged, on seeds 1 and 2:",
    "  round 1 flies 85% and 85% of the fresh held-out scenes (seed 0: 84%) and 79% and",
    "  86% of these first 20 per row, against this study's `dagger` 73% and 73%. Pooled",
    "  over seeds 0-2 on the fresh scenes: walls 70% and train/columns 81% still miss.",
    "- [`probe_v34.md`](probe_v34.md): probe v11's recipe on four times the demos (800",
    "  flights) at four times the steps, seed 0: BC 71% held-out (a first run on another",
    "  machine: 77%), its DAgger round 1 82%, and 84% on the fresh held-out scenes against",
    "  probe v11's policy's 76% (86% fenced against 82%; moved-start 92%). It passes probe",
    "  v27's rule and is the policy now in `models/`; this study measured the one before.",
    "- [`probe_v33.md`](probe_v33.md): the shipped policy inside `toolkit fence` (a",
    "  barrier on the command at the scene's bounds, 0.5 m, 1/s) flies 82% of the fresh",
    "  held-out scenes against 76% unfenced (walls 70% against 50%), no row lower and no",
    "  flight out of the volume, so the README recommends the fence; study v5's `fenced`",
    "  arm carries it.",
    "- [`probe_v32.md`](probe_v32.md): the shipped recipe mirrored (`--mirror`) on seed 2",
    "  flies 79% held-out on all 60 scenes per row after DAgger round 1 against 74%",
    "  unmirrored (probe v31; moved-start 90% against 97%), the lift set before the run;",
    "  mirrored round 1 over seeds 0-2 on the seen scenes: 68%, 83%, 78% (unmirrored",
    "  74%, 73%, 68%). On the fresh scenes 80%, under the 82% that would replace the",
    "  shipped policy.",
    "- [`probe_v31.md`](probe_v31.md): the shipped recipe, unchanged, on a third seed",
    "  (seed 2) flies 68% held-out after DAgger round 1 on the 20 seen scenes per row",
    "  (seeds 0 and 1: 70-77%) and 77% on the 40 fresh ones (the shipped policy: 76%;",
    "  walls 55% against 50%, moved-start 95% against 100%): the recipe holds on a new",
    "  seed, but this seed does not pass the 82% that would replace the shipped policy.",
    "- [`probe_v30.md`](probe_v30.md): the shipped recipe on labels from an expert that",
    "  slows within 1.5 m of obstacles (`--expert-slow 1.5`) flies 66% of the fresh",
    "  held-out scenes after DAgger round 1 on seed 0 (the shipped policy: 76%; moved-start",
    "  65% against 100%), under the 79% set before the run: slower flights (90 steps",
    "  against 79), more crashes.",
    "- [`probe_v29.md`](probe_v29.md): the `ours` step four times as long (12000 env",
    "  steps) with the anchor ten times looser (weight 1) flies 71% and 74% of the fresh",
    "  held-out scenes on DDPG seeds 0 and 1 (the shipped policy: 76%; walls 44% pooled",
    "  against 50%), and seed 0 dips 10 points during fine-tuning: it misses every rule.",
    "- [`probe_v28.md`](probe_v28.md): the study's `ours` step (critic warm-start, 3000",
    "  DDPG env steps, anchor weight 10) from the shipped policy flies 76% and 74% of 40",
    "  fresh held-out scenes per row on DDPG seeds 0 and 1 (the shipped policy: 76%); its",
    "  largest dip during fine-tuning is 5 points, so `ours` meets the dip target, but at",
    "  75% pooled misses the 76% set before the run.",
    "- [`probe_v27.md`](probe_v27.md): probe v26's seed-1 mirrored round 1 on 40 fresh",
    "  scenes per row flies 80% held-out (the shipped policy: 76%; walls 62% against",
    "  50%), under the 82% set before the run, so the shipped policy stays.",
    "- [`probe_v26.md`](probe_v26.md): the shipped recipe with BC and DAgger's",
    "  retraining on left-right mirrored samples (`--mirror`) flies 68% and 83% held-out",
    "  after DAgger round 1 on seeds 0 and 1 (unmirrored, channels-last: 74% and 73%),",
    "  76% pooled; seed 0 misses the 69% floor set before the run, so it stays an option.",
    "- [`probe_v25.md`](probe_v25.md): the shipped recipe with BC and DAgger's",
    "  retraining run channels-last (the network unchanged) flies 74% and 73%",
    "  held-out after DAgger round 1 on seeds 0 and 1 (the default layout: 77% and",
    "  70%), over the 69% bar set before the run; BC trains in 12-14 minutes, not 19.",
    "- [`probe_v24.md`](probe_v24.md): the shipped recipe on a bias-free, channels-last",
    "  frame encoder (since reverted) flies 66% held-out after DAgger round 1 on seed 0",
    "  (the shipped policy: 77%), below the 69% bar set before the run.",
    "- [`probe_v23.md`](probe_v23.md): the shipped recipe on labels from the 0.5 m",
    "  expert flies 76% held-out after DAgger round 1 on seed 0 (0.35 m: 77%), train",
    "  75% (60%) but moved-start 85% (100%); its crashes still under-steer.",
    "- [`probe_v22.md`](probe_v22.md): the shipped policy steering 1.5 or 2 times as",
    "  hard across the goal (`toolkit steer`) flies 7% and 1% held-out (77% unsteered), its",
    "  flights overshooting the line to the goal and leaving the volume.",
    "- [`probe_v21.md`](probe_v21.md): the shipped recipe with the steering labels",
    "  weighed up (`--dodge-weight 8`) flies 60% held-out as BC (unweighted: 69%) and 52%",
    "  after DAgger round 1 (77%) on seed 0; its crashes still under-steer (0.12-0.14",
    "  sideways where the labels ask about 0.5).",
    "- [`probe_v20.md`](probe_v20.md): the shipped recipe with 3 action hypotheses",
    "  (`--modes 3`, relaxed winner-takes-all) flies 31% held-out as BC (one output:",
    "  69%) and 46% after DAgger round 1 (77%) on seed 0, most BC failures flying past",
    "  the goal; the shipped policy's crashes under-steer (0.16 sideways where the",
    "  labels ask 0.52).",
    "- [`probe_v19.md`](probe_v19.md): the shipped policy on 40 fresh scenes per row, which",
    "  no pick has seen, flies 76% held-out against 77% on the 20 it was picked on (walls",
    "  50% against 65%; moved-start 100% on both); the straight line 42% on both.",
    "- [`probe_v18.md`](probe_v18.md): the shipped recipe with `--no-gru` (frames as",
    "  channels) flies 53% and 57% held-out as BC (the GRU: 69% and 62%) and 44% and 49%",
    "  after DAgger round 1 (the GRU: 77% and 70%); most of the round's failures fly past",
    "  the goal on its +y side and out of the far end. The shipped policy is unchanged.",
    "- [`probe_v17.md`](probe_v17.md): the shipped policy's DAgger round 1 at a third of",
    "  the rate or with half the updates flies 64% and 63% held-out from probe v14's BC",
    "  (the default round: 68%) and 66% and 74% from probe v16's (62%); neither beats the",
    "  default from both BCs, and the default round run again flies 55% against 62%. The",
    "  shipped policy is unchanged.",
    "- [`probe_v16.md`](probe_v16.md): BC with an auxiliary depth head (gray frames in,",
    "  pooled inverse depth learned from a depth collection of the same flights) flies 67%",
    "  and 69% held-out on BC seeds 0 and 1 (without it: 69% and 62%); the shipped",
    "  policy's DAgger round 1 from seed 0's 62% (the shipped policy: 77%). The shipped",
    "  policy is unchanged.",
    "- [`probe_v15.md`](probe_v15.md): BC on the wide demos plus 100 `forest` flights",
    "  flies 72% and 71% held-out on BC seeds 0 and 1 (the two-family demos: 69% and 62%),",
    "  but the shipped policy's DAgger round 1 from it 57% and 73% (from the two-family BC:",
    "  77% and 70%). The shipped policy is unchanged.",
    "- [`probe_v14.md`](probe_v14.md): BC with camera augmentation flies 61% held-out",
    "  against 69% unaugmented (its validation loss is no lower), and the shipped policy's",
    "  DAgger round 1 from it 68% against 77%. The shipped policy and that round as one",
    "  ensemble: 73%.",
    "- [`probe_v13.md`](probe_v13.md): BC at 12000 steps in place of 6000 flies 67%",
    "  held-out against 69% (its demo validation loss stops falling near step 4000). The",
    "  shipped policy's DAgger round 1 from it collapses to 37%, under the straight line:",
    "  most of its failures fly past the goal and out of the far end.",
    "- [`probe_v12.md`](probe_v12.md): three chains go on from the shipped policy (77%",
    "  held-out). At round 1's fallback radius the later rounds hold their ground (77% ->",
    "  73% -> 78% on `cylinders`; 77% -> 72% -> 77% on `columns`, then `cylinders`); the",
    "  study's growing radius falls to 65% in one round. The ends as one ensemble: 76%.",
    "- [`probe_v11.md`](probe_v11.md): DAgger relabelled by the 0.35 m expert, from",
    "  both `bc-taut-wide` seeds, ends at 69% held-out on each; seed 0's curve peaks after",
    "  round 1 (69% -> 77% -> 73% -> 69%), as probes v8's and v9's did. Round 1's policy",
    "  flies 77% and 70% (seeds 0 and 1; 74% pooled, moved-start 100%); seed 0's is now",
    "  the shipped policy.",
    "- [`probe_v10.md`](probe_v10.md): four times the training flights (800, 62.7k",
    "  frames) leave velocity-free BC at 58% held-out (probe v9: 60%); labels from an",
    "  expert that plans 0.35 m clear of obstacles (`--expert-margin 0.35`) give 69% and",
    "  62% on two BC seeds (66% pooled), a few points over the default margin's 58-64%.",
    "- [`probe_v9.md`](probe_v9.md): taut expert plans make labels consistent (median",
    "  disagreement 0.004, 95th percentile 0.048 action units, against 0.085 and 0.40) but",
    "  do not lift unseen shapes. On seed 0, BC at 6000 steps flies 60% held-out against 64%",
    "  (train/columns 65% against 45%), DAgger from it ends at 62% against 64%, and BC with",
    "  the velocity term falls to 33% against 70%.",
    "- [`probe_v8.md`](probe_v8.md): DAgger from probe v7's 6000-step BC. On seed 0,",
    "  held-out success goes 64% (BC) -> 71% -> 62% -> 64% over the rounds (this study's",
    "  DAgger also ends at 64% on seed 0, from a 22% BC); fine-tuning on top flies 67% with",
    "  no dip. With the velocity term DAgger falls to 53% (moved-start 20%).",
    "- [`probe_v7.md`](probe_v7.md): this study's BC recipe stops learning too soon. On",
    "  seed 0, BC at 6000 steps in place of 3000 flies 70% of held-out scenes against 36% on",
    "  labels with the velocity term (the shipped policy: 71%). On this study's velocity-free",
    "  labels it flies 64% against 22-24%. `forest` demos do not help it (54%).",
    "- [`probe_v6.md`](probe_v6.md): the chain with every `cylinders` training scene a",
    "  `forest` scene (per-scene density and size scale). BC alone flies 47% and 39% of",
    "  held-out scenes (seeds 0 and 1) against 24% (seed 0); after DAgger 66% and 66%",
    "  against this study's 64% and 63% on the same seeds.",
    "- [`probe_v5.md`](probe_v5.md): on seed 0, more DAgger flights (4 more iterations)",
    "  or as many more updates on the same aggregate: neither lifts held-out success",
    "  (59% and 64% against 64%). More flights lift train/columns and moved-start only;",
    "  more updates halve the training loss and leave the validation loss flat.",
    "- [`probe_v4.md`](probe_v4.md): why the labels are velocity-free here. With the",
    "  expert's velocity-error term, BC flies better but DAgger collapses: the learner",
    "  copies its own velocity and ignores labels that say turn.",
    "- [`probe_v3.md`](probe_v3.md): study v2's DAgger drop and longer BC schedules.",
    "",
]
