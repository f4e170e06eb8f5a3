"""Round-3 probes on study v2's seed-0 runs: why does DAgger lower held-out success, and
does a longer, decaying BC schedule help? Every arm flies the same suite scenes.

Arms (all from study v2's data, seed 0):
  bc            study v2's BC (3000 steps, Adam 3e-4 constant, best validation weights)
  dagger        study v2's DAgger (2 iterations, retrained at 3e-4, best validation weights)
  dagger-fix    DAgger retrained at 1e-4 with warm-up + cosine, last weights (-it1: its
                first iteration, held-out suite only)
  retrain-demos the control: that retraining recipe on the demos alone, from bc
  bc-cosine     BC for 6000 steps, 3e-4 with warm-up + cosine decay

    python -m experiments.probe_v3   # needs out/study-v2-full (make results); resumes
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.study import ROOT, SUITES, toolkit

ARMS = ("straight", "bc", "dagger", "dagger-fix-it1", "dagger-fix", "retrain-demos", "bc-cosine")


def run_probes(study: Path, out: Path, episodes: int, workers: int) -> dict[str, str]:
    w = ["--workers", str(workers)]
    demos, bc = study / "demos", study / "bc-s0"
    retrain = ["--steps", "1000", "--lr", "1e-4", "--schedule", "cosine", "--keep", "last"]
    toolkit(out, "dagger", "--init", str(bc), "--dataset", str(demos),
            "--out", str(out / "dagger-fix"),
            "--iterations", "2", "--episodes", "30", "--family", "cylinders",
            "--eval-episodes", "0", "--seed", "0", *retrain, *w)  # fmt: skip
    toolkit(out, "pretrain", "--dataset", str(demos), "--init", str(bc), "--seed", "1",
            "--out", str(out / "retrain-demos"), *retrain)  # fmt: skip
    toolkit(out, "pretrain", "--dataset", str(demos), "--out", str(out / "bc-cosine"), "--steps",
            "6000", "--lr", "3e-4", "--schedule", "cosine", "--seed", "0")  # fmt: skip
    policies = {
        "straight": "straight",
        "bc": str(bc),
        "dagger": str(study / "dagger-s0"),
        "dagger-fix-it1": str(out / "dagger-fix" / "iter-1" / "policy"),
        "dagger-fix": str(out / "dagger-fix"),
        "retrain-demos": str(out / "retrain-demos"),
        "bc-cosine": str(out / "bc-cosine"),
    }
    for arm, policy in policies.items():
        for suite in ("heldout",) if arm.endswith("-it1") else SUITES:
            where = out / "eval" / arm / suite
            if not (where / "results.json").exists():
                toolkit(out, "eval", "--policy", policy, "--suite", suite,
                        "--episodes", str(episodes), "--out", str(where),
                        "--no-videos", *w)  # fmt: skip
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


def offline_mse(study: Path, out: Path, samples: int = 1500) -> dict:
    """BC loss (MSE to the expert's label) of BC, the control and DAgger's first retrain, on
    BC's held-out demo episodes and on the learner states of DAgger's first flights."""
    from toolkit.agents.bc import evaluate
    from toolkit.agents.policy import load_actor
    from toolkit.datasets.memory import FrameStore, TransitionSampler

    demos = FrameStore.load(study / "demos")
    flights = FrameStore.load(out / "dagger-fix" / "iter-1" / "flights")
    val = demos.split_episodes(0.1, 0)[1][:samples]
    learner_states = np.arange(min(samples, len(flights)))
    runs = {
        "bc": study / "bc-s0",
        "retrain-demos": out / "retrain-demos",
        "dagger-fix-it1": out / "dagger-fix" / "iter-1" / "policy",
    }
    result = {}
    for arm, run in runs.items():
        actor, norm, _ = load_actor(run)
        result[arm] = {
            "demo_val": evaluate(actor, TransitionSampler(demos, val), val, norm, 256),
            "learner_states": evaluate(
                actor, TransitionSampler(flights, learner_states), learner_states, norm, 256
            ),
        }
    return result


def write_table(out: Path, docs: Path, study: Path) -> Path:
    data = {arm: outcomes(out / "eval" / arm) for arm in ARMS if (out / "eval" / arm).exists()}
    rows = list(data["bc"]["rows"])
    short = [r.split("/")[-1] for r in rows]
    lines = [
        "| arm | " + " | ".join(short) + " | held-out mean | crashes into bounds |",
        "|---|" + "---|" * (len(rows) + 2),
    ]
    for arm, d in data.items():
        held = [v for r, v in d["rows"].items() if r.startswith("heldout/")]
        cells = " | ".join(f"{100 * d['rows'][r]:.0f}%" if r in d["rows"] else "" for r in rows)
        lines.append(
            f"| {arm} | {cells} | {100 * sum(held) / max(len(held), 1):.0f}% | "
            f"{d['out_of_bounds']}/{d['crashes']} |"
        )
    mse = offline_mse(study, out)
    lines += [
        "",
        "BC loss (MSE to the expert's label) on BC's held-out demo episodes and on the learner",
        "states of DAgger's first flights (retrain-demos drew its own split, seed 1, so some of",
        "BC's held-out episodes were in its training data; the others never saw them):",
        "",
        "| run | held-out demos | learner states |",
        "|---|---|---|",
        *(f"| {arm} | {m['demo_val']:.4f} | {m['learner_states']:.4f} |" for arm, m in mse.items()),
    ]
    (docs / "probe_v3.json").write_text(json.dumps({"arms": data, "offline_mse": mse}, indent=1))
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
    print(write_table(args.out, args.docs, args.study))


if __name__ == "__main__":
    main()
