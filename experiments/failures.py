"""How the shipped policy fails (issue 13, after probe v43). Probes v40-v43 left the same
walls scenes failed by every seed, and `walls_view` guessed at the camera's edge; probe
v43's wider camera did not fly them. This flies the shipped policy on the first 60 scenes
of every suite row (probe v40's scenes) and sorts each failure as `toolkit eval` now
does (`toolkit.eval.metrics.failure`): against an obstacle, out through the ceiling, the
floor, a side or an end of the flight volume, or out of time. It also records how far
each failed flight climbed above its start. Figures: the shipped policy's flight beside
the expert's on the first failed walls scenes.

    python -m experiments.failures   # about 6 minutes
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np

from experiments import probe_v19, probe_v40
from experiments.results import ROW_ORDER, write_probe_docs
from experiments.study import ROOT, SCALES, SHIPPED, SUITES, evaluate
from toolkit.eval.metrics import FAILURES, failure
from toolkit.eval.suites import suite_rows

OUT = ROOT / "out" / "failures"
NAME = "failures"
FIGURES = 3  # failed walls scenes drawn beside the expert


def run(out: Path, workers: int = 2) -> None:
    evaluate(out, "shipped", 0, str(SHIPPED), SUITES, probe_v40.flights(SCALES["v6"]), workers)


def sorted_failures(out: Path, arm: str = "shipped", seed: int = 0) -> dict[str, dict]:
    """Row -> {"episodes", "failed", kinds: counts, "climb_m": median climb of the failed},
    from the evaluations under out/eval/ARM-SEED."""
    rows: dict[str, dict] = {}
    for suite in SUITES:
        where = out / "eval" / f"{arm}-{seed}" / suite
        episodes = json.loads((where / "results.json").read_text())["episodes"]
        paths = json.loads((where / "trajectories.json").read_text())
        scenes = suite_rows(suite, max(e["index"] for e in episodes) + 1)
        for row in dict.fromkeys(e["row"] for e in episodes):
            mine = [e for e in episodes if e["row"] == row]
            counts: Counter = Counter()
            climbs = []
            for e in mine:
                path = np.array(paths[f"{row}#{e['index']}"])
                scene = scenes[row][e["index"]]
                k = failure(e, path[-1], scene.bounds_min, scene.bounds_max)
                if k is not None:
                    counts[k] += 1
                    climbs.append(float(path[:, 2].max() - path[0, 2]))
            rows[row] = {"episodes": len(mine), "failed": sum(counts.values()),
                         **{k: counts[k] for k in FAILURES},
                         "climb_m": float(np.median(climbs)) if climbs else 0.0}  # fmt: skip
    return {r: rows[r] for r in ROW_ORDER if r in rows}


def figures(out: Path, docs: Path, n: int = FIGURES) -> list[str]:
    """The first `n` failed walls scenes, the shipped policy's flight beside the expert's."""
    from toolkit.eval.runner import EvalConfig, eval_episode, row_outcome
    from toolkit.sim.draw import plot_scene

    where = out / "eval" / "shipped-0" / "heldout"
    episodes = json.loads((where / "results.json").read_text())["episodes"]
    paths = json.loads((where / "trajectories.json").read_text())
    failed = [e for e in episodes if e["row"] == "heldout/walls" and not e["success"]][:n]
    scenes = suite_rows("heldout", probe_v19.episodes(SCALES["v6"]))["heldout/walls"]
    cfg = EvalConfig(policy="expert", episodes=1, suite="heldout", workers=1, videos=False,
                     expert_margin=SCALES["v6"].expert_margin)  # fmt: skip
    names = []
    for e in failed:
        expert = eval_episode(cfg, "heldout/walls", e["index"], scenes[e["index"]], False)
        name = f"failures_walls_{e['index']}.png"
        plot_scene(scenes[e["index"]], docs / "figures" / name,
                   [np.array(paths[f"heldout/walls#{e['index']}"]),
                    np.array(expert["trajectory"])],
                   [row_outcome(e), row_outcome(expert)],
                   title=f"walls #{e['index']}: shipped ({row_outcome(e)}) and the expert "
                         f"({row_outcome(expert)})")  # fmt: skip
        names.append(name)
    return names


def report(out: Path, docs: Path) -> Path:
    rows = sorted_failures(out)
    lines = [
        "# How the shipped policy fails",
        "",
        "Written by `python -m experiments.failures` from a real run.",
        "",
        f"The shipped policy (`{SHIPPED.name}`) on the first {probe_v19.episodes(SCALES['v6'])} "
        "scenes of every suite row, each failure sorted by where the flight ended: against "
        "an obstacle (the ground included), out through a bound of the flight volume "
        "(ceiling, floor, sides, start end, far end), or out of time. `climb`: the median "
        "height the failed flights rose above their start.",
        "",
        "| row | flights | failed | " + " | ".join(FAILURES) + " | climb |",
        "|---|---|---|" + "---|" * len(FAILURES) + "---|",
    ]
    for row, r in rows.items():
        cells = [
            row,
            r["episodes"],
            r["failed"],
            *(r[k] for k in FAILURES),
            f"{r['climb_m']:.1f} m",
        ]
        lines.append("| " + " | ".join(map(str, cells)) + " |")
    names = figures(out, docs)
    if names:
        lines += ["", "The shipped policy's flight (first line) beside the expert's on the "
                  "first failed walls scenes (top: seen from above; bottom: from the side):",
                  "", *(f"![{n}](figures/{n})" for n in names)]  # fmt: skip
    return write_probe_docs(docs, NAME, lines, {"rows": rows, "figures": names})


if __name__ == "__main__":
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    run(OUT)
    print(f"wrote {report(OUT, ROOT / 'docs')}")
