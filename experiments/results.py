"""docs/results.md and docs/results.json from the v2 study's evaluations.

Every arm faces the same scenes (the suites' fixed seeds). Success is pooled over seeds
with a Wilson 95% interval; the IQM is over seeds x held-out rows (rliable, bootstrap CI).
A learned arm's row is marked when it does not beat `straight` there: on that row it has
not learned to avoid obstacles.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from toolkit.agents.checkpoint import read_metrics
from toolkit.eval.metrics import iqm_with_ci, wilson_interval
from toolkit.eval.report import bar_chart, rate_cell
from toolkit.utils.plotting import line_plot

ARMS = {
    "straight": "obstacle-blind straight line",
    "expert": "OMPL expert (plan follower)",
    "bc": "BC (consistent expert, DART, widened cylinders)",
    "dagger": "BC + DAgger",
}
ROW_ORDER = ["train/columns", "heldout/boxes", "heldout/spheres", "heldout/capsules",
             "heldout/walls", "heldout/mixed", "moved-start"]  # fmt: skip


def _episodes(out: Path, arm: str) -> list[list[dict]]:
    """Per seed: every episode row of the arm's three suite evaluations."""
    seeds = []
    # "dagger-0", not "dagger-it1-0": an arm's seeds are its name and a number.
    for run in sorted(
        p for p in (out / "eval").glob(f"{arm}-*") if p.name[len(arm) + 1 :].isdigit()
    ):
        rows = []
        for f in sorted(run.glob("*/results.json")):
            rows += json.loads(f.read_text())["episodes"]
        if rows:
            seeds.append(rows)
    return seeds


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
        }
    held = [r for r in ROW_ORDER if r.startswith("heldout/") and r in rows]
    scores = np.array(
        [[np.mean([e["success"] for e in s if e["row"] == r]) for r in held] for s in seeds]
    )
    iqm, ci = iqm_with_ci(scores) if scores.size else (float("nan"), (np.nan, np.nan))
    return {"rows": rows, "seeds": len(seeds), "heldout_iqm": iqm, "heldout_iqm_ci": list(ci)}


def _pct(x: float) -> str:
    return f"{100 * x:.0f}%"


def write_results(out: Path, docs: Path, scale) -> Path:
    docs.mkdir(parents=True, exist_ok=True)
    (docs / "figures").mkdir(exist_ok=True)
    pooled = {arm: pool(_episodes(out, arm)) for arm in ARMS}
    straight = pooled["straight"]["rows"]
    lines = [
        "# Results study v2",
        "",
        "Written by `python -m experiments.study` (`make results`) from a real run on a",
        "2-core CPU, no GPU. Scale: "
        + ", ".join(f"{k}={v}" for k, v in asdict(scale).items())
        + ".",
        "",
        "Success pooled over seeds (Wilson 95% interval). **Bold**: a learned arm beats the",
        "obstacle-blind straight line on that row; *(≤ straight)*: it does not, so on that row",
        "it has not learned to avoid obstacles. IQM: over seeds x held-out rows.",
        "",
        "| arm | seeds | " + " | ".join(ROW_ORDER) + " | held-out IQM |",
        "|---|---|" + "---|" * len(ROW_ORDER) + "---|",
    ]
    for arm, label in ARMS.items():
        p = pooled[arm]
        cells = []
        for row in ROW_ORDER:
            r = p["rows"].get(row)
            if r is None:
                cells.append("-")
                continue
            text = rate_cell(r)
            if arm in ("bc", "dagger") and row in straight:
                beats = r["success_rate"] > straight[row]["success_rate"]
                text = f"**{text}**" if beats else f"{text} *(≤ straight)*"
            cells.append(text)
        lo, hi = p["heldout_iqm_ci"]
        iqm = f"{_pct(p['heldout_iqm'])} [{100 * lo:.0f}, {100 * hi:.0f}]"
        lines.append(f"| {arm}: {label} | {p['seeds']} | " + " | ".join(cells) + f" | {iqm} |")
    curves = {}
    for run in sorted(out.glob("dagger-s*")):
        curves[run.name] = read_metrics(run)
    # Iteration 0 is BC, the last the dagger arm; the ones between when they were evaluated.
    stages = {0: pooled["bc"], scale.dagger_iterations: pooled["dagger"]}
    for i in range(1, scale.dagger_iterations):
        stages[i] = pool(_episodes(out, f"dagger-it{i}"))
    held = [r for r in ROW_ORDER if r.startswith("heldout/")]
    curve = {
        i: float(np.mean([p["rows"][r]["success_rate"] for r in held]))
        for i, p in sorted(stages.items())
        if all(r in p["rows"] for r in held)
    }
    figure = line_plot(
        docs / "figures" / "dagger_curve_v2.png",
        [(list(curve), [100 * c for c in curve.values()], "held-out success (mean of rows)")],
        "DAgger iteration (0 = BC)",
        "success (%)",
        "DAgger, pooled over seeds",
        hline=(100 * float(np.mean([straight[r]["success_rate"] for r in held])), "straight"),
        ylim=(0, 100),
    )
    lines += ["", "## DAgger iterations", ""]
    lines.append(
        "Held-out success (mean of the five rows, pooled over seeds) per iteration, 0 being"
        " BC: " + ", ".join(f"{i}: {_pct(c)}" for i, c in curve.items()) + "."
    )
    lines += ["", f"![DAgger curve]({figure.relative_to(docs)})", ""]
    for name, rows in curves.items():
        for r in rows:
            lines.append(
                f"- {name} iteration {r['iteration']}: fallback radius {r['fallback_radius']} m, "
                f"training-flight success {_pct(r['learner_success'])}, "
                f"{r['aggregate_frames']} frames aggregated"
            )
    evals = [(arm, {"suites": pooled[arm]["rows"]}) for arm in ARMS if pooled[arm]["rows"]]
    chart = bar_chart(evals, docs / "figures" / "success_v2.png")
    lines += ["", f"![success per row]({chart.relative_to(docs)})", ""]
    if (docs / "probe_v3.md").exists():
        lines += [
            "## Round-3 probes",
            "",
            "Why DAgger lowered success, and what a longer or continued BC schedule buys:",
            "[`probe_v3.md`](probe_v3.md) (`python -m experiments.probe_v3`, seed 0, the same",
            "scenes). The drop comes with the DAgger flights, not the retraining recipe; the",
            "shipped model is that probe's `retrain-demos` arm.",
            "",
        ]
    (docs / "results.json").write_text(
        json.dumps(
            {
                "scale": asdict(scale),
                "pooled": pooled,
                "dagger": curves,
                "dagger_heldout_curve": curve,
            },
            indent=2,
        )
    )
    path = docs / "results.md"
    path.write_text("\n".join(lines) + "\n")
    return path
