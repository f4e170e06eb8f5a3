"""Round-3 probes on study v2's seed-0 runs: why does DAgger lower held-out success, and
does a longer, decaying BC schedule help? Every arm flies the same suite scenes.

Arms (all from study v2's data, seed 0):
  bc            study v2's BC (3000 steps, Adam 3e-4 constant, best validation weights)
  dagger        study v2's DAgger (2 iterations, retrained at 3e-4, best validation weights)
  dagger-fix    the same flights' recipe, retrained at 1e-4 with warm-up + cosine, last weights
  retrain-demos the control: that retraining recipe on the demos alone, from bc
  bc-cosine     BC for 6000 steps, 3e-4 with warm-up + cosine decay

    python -m experiments.probe_v3   # needs out/study-v2-full (make results); resumes
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from experiments.study_v2 import ROOT, SUITES, toolkit

ARMS = ("straight", "bc", "dagger", "dagger-fix", "retrain-demos", "bc-cosine")


def run_probes(study: Path, out: Path, episodes: int, workers: int) -> dict[str, str]:
    w = ["--workers", str(workers)]
    demos, bc = study / "demos", study / "bc-s0"
    retrain = ["--steps", "1000", "--lr", "1e-4", "--schedule", "cosine", "--keep", "last"]
    toolkit("dagger", "--init", str(bc), "--dataset", str(demos), "--out", str(out / "dagger-fix"),
            "--iterations", "2", "--episodes", "30", "--family", "cylinders",
            "--eval-episodes", "0", "--seed", "0", *retrain, *w)  # fmt: skip
    toolkit("pretrain", "--dataset", str(demos), "--init", str(bc), "--seed", "1",
            "--out", str(out / "retrain-demos"), *retrain)  # fmt: skip
    toolkit("pretrain", "--dataset", str(demos), "--out", str(out / "bc-cosine"), "--steps",
            "6000", "--lr", "3e-4", "--schedule", "cosine", "--seed", "0")  # fmt: skip
    policies = {
        "straight": "straight",
        "bc": str(bc),
        "dagger": str(study / "dagger-s0"),
        "dagger-fix": str(out / "dagger-fix"),
        "retrain-demos": str(out / "retrain-demos"),
        "bc-cosine": str(out / "bc-cosine"),
    }
    for arm, policy in policies.items():
        for suite in SUITES:
            where = out / "eval" / arm / suite
            if not (where / "results.json").exists():
                toolkit("eval", "--policy", policy, "--suite", suite, "--episodes", str(episodes),
                        "--out", str(where), "--no-videos", *w)  # fmt: skip
    return policies


def outcomes(eval_dir: Path) -> dict:
    """Per row: success rate, and how the failures ended (an obstacle, or the arena's
    bounds with clearance left: the flights that overshoot the goal)."""
    rows, episodes = {}, []
    for f in sorted(eval_dir.glob("*/results.json")):
        r = json.loads(f.read_text())
        rows.update({row: s["success_rate"] for row, s in r["suites"].items()})
        episodes += r["episodes"]
    crashes = [e for e in episodes if e["collision"]]
    bounds = [e for e in crashes if e["min_clearance"] > 0.05]
    return {
        "rows": rows,
        "episodes": len(episodes),
        "crashes": len(crashes),
        "out_of_bounds": len(bounds),
    }


def write_table(out: Path, docs: Path) -> Path:
    data = {arm: outcomes(out / "eval" / arm) for arm in ARMS if (out / "eval" / arm).exists()}
    rows = list(next(iter(data.values()))["rows"])
    short = [r.split("/")[-1] for r in rows]
    lines = [
        "| arm | " + " | ".join(short) + " | held-out mean | crashes into bounds |",
        "|---|" + "---|" * (len(rows) + 2),
    ]
    for arm, d in data.items():
        held = [v for r, v in d["rows"].items() if r.startswith("heldout/")]
        cells = " | ".join(f"{100 * d['rows'].get(r, float('nan')):.0f}%" for r in rows)
        lines.append(
            f"| {arm} | {cells} | {100 * sum(held) / max(len(held), 1):.0f}% | "
            f"{d['out_of_bounds']}/{d['crashes']} |"
        )
    (docs / "probe_v3.json").write_text(json.dumps(data, indent=1) + "\n")
    path = docs / "probe_v3.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--study", type=Path, default=ROOT / "out" / "study-v2-full")
    p.add_argument("--out", type=Path, default=ROOT / "out" / "probe-v3")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--docs", type=Path, default=ROOT / "docs")
    p.add_argument("--table-only", action="store_true", help="only rewrite the table")
    args = p.parse_args()
    if not args.table_only:
        run_probes(args.study, args.out, args.episodes, args.workers)
    print(write_table(args.out, args.docs))


if __name__ == "__main__":
    main()
