"""Do flights come out the same on another CPU? (issue 13, docs/design.md's determinism
section). The expert's labels and the env are meant to be functions of the state and the
scene alone; `constraints.txt` pins the libraries, but numpy, OpenBLAS, MuJoCo and torch
dispatch to the vector units each CPU has. This flies study v6's obstacle-blind line, OMPL
expert and shipped policy again, on the same 140 scenes with the same settings, and
compares every episode's record (steps, outcome, path length, the expert's path length,
clearance, return) float for float with the ones study v6 logged on its machines
(`docs/study-v6/eval`). It names the vector units of the machine it ran on, and keeps the
totals of earlier runs on other CPUs.

    python -m experiments.machine_check   # about 5 minutes
"""

from __future__ import annotations

import json
import platform
from pathlib import Path

from experiments.results import write_probe_docs
from experiments.study import ROOT, SCALES, SHIPPED, SUITES, evaluate

ARMS = {"straight": "straight", "expert": "expert", "shipped": str(SHIPPED)}
STUDY_EVAL = ROOT / "docs" / "study-v6" / "eval"
OUT = ROOT / "out" / "machine-check"
FEATURES = ("avx2", "avx512f", "avx512_bf16", "amx_bf16")
NAME = "machine_check"
OUTCOMES = ("success", "collision", "out_of_bounds", "timeout")
TOTALS = ("episodes", "identical", "same_outcome", "same_steps")


def cpu() -> dict:
    """The CPU's model and which of FEATURES it has (Linux; empty elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return {"model": platform.processor(), "features": []}
    model = next((ln.split(":", 1)[1].strip() for ln in text.splitlines()
                  if ln.startswith("model name")), "")  # fmt: skip
    flags = set(next((ln.split(":", 1)[1].split() for ln in text.splitlines()
                      if ln.startswith("flags")), []))  # fmt: skip
    return {"model": model, "features": [f for f in FEATURES if f in flags]}


def episodes(path: Path) -> dict[tuple[str, int], dict]:
    return {(e["row"], e["index"]): e for e in json.loads(path.read_text())["episodes"]}


def compare(ours: dict, theirs: dict) -> dict:
    """Episodes equal field for field, with the same outcome, with the same number of steps,
    and the largest difference in any number."""
    same = outcome = steps = 0
    worst = 0.0
    for key, mine in ours.items():
        other = theirs[key]
        # Records written before eval sorted failures lack "failure": compare what both hold.
        shared = mine.keys() & other.keys()
        same += all(mine[f] == other[f] for f in shared)
        outcome += all(mine[f] == other[f] for f in OUTCOMES)
        steps += mine["steps"] == other["steps"]
        for field in shared:
            x = mine[field]
            if isinstance(x, float) and isinstance(other[field], float):
                worst = max(worst, abs(x - other[field]))
    return {"episodes": len(ours), "identical": same, "same_outcome": outcome,
            "same_steps": steps, "max_abs_diff": worst}  # fmt: skip


def run(out: Path, workers: int = 2) -> None:
    for arm, policy in ARMS.items():
        evaluate(out, arm, 0, policy, SUITES, SCALES["v6"], workers)


def report(out: Path, docs: Path) -> Path:
    table = {arm: {suite: compare(episodes(out / "eval" / f"{arm}-0" / suite / "results.json"),
                                  episodes(STUDY_EVAL / f"{arm}-0" / f"{suite}.json"))
                   for suite in SUITES} for arm in ARMS}  # fmt: skip
    here = cpu()
    lines = [
        "# Do flights come out the same on another CPU?",
        "",
        "Written by `python -m experiments.machine_check` from a real run.",
        "",
        f"This machine: {here['model'] or 'unknown'}, with "
        f"{', '.join(here['features']) or 'none'} of {', '.join(FEATURES)}. It flew study "
        "v6's first 20 scenes per suite row again (the study's settings) and compared each "
        "episode's record with the one study v6 logged (`docs/study-v6/eval`), field for "
        "field: steps, outcome, path length, the expert's path length, clearance, return.",
        "",
        "| arm | suite | episodes | identical | same outcome | same steps | largest difference |",
        "|---|---|---|---|---|---|---|",
    ]
    for arm, suites in table.items():
        for suite, c in suites.items():
            diff = "0" if c["max_abs_diff"] == 0 else f"{c['max_abs_diff']:.3g}"
            lines.append(f"| {arm} | {suite} | {c['episodes']} | {c['identical']} | "
                         f"{c['same_outcome']} | {c['same_steps']} | {diff} |")  # fmt: skip
    total = {k: sum(c[k] for s in table.values() for c in s.values())
             for k in TOTALS}  # fmt: skip
    lines += ["", f"{total['identical']} of {total['episodes']} episodes identical, "
              f"{total['same_outcome']} with the same outcome, {total['same_steps']} with the "
              "same number of steps."]  # fmt: skip
    others = [m for m in earlier(docs) if m["cpu"] != here]
    if others:
        lines += ["", "Earlier runs on other CPUs (their totals over the suites):", "",
                  "| CPU | vector units | arm | episodes | identical | same outcome |",
                  "|---|---|---|---|---|---|"]  # fmt: skip
        for m in others:
            name = f"{m['cpu']['model'] or 'unknown'} | {', '.join(m['cpu']['features']) or 'none'}"
            for arm, suites in m["table"].items():
                n = [sum(c[k] for c in suites.values()) for k in TOTALS[:3]]
                lines.append(f"| {name} | {arm} | {' | '.join(map(str, n))} |")
    data = {"cpu": here, "table": table, **total, "earlier": others}
    return write_probe_docs(docs, NAME, lines, data)


def earlier(docs: Path) -> list[dict]:
    """The runs that docs/machine_check.json holds: its latest and those before it."""
    path = docs / f"{NAME}.json"
    if not path.exists():
        return []
    data = json.loads(path.read_text())
    return [*data.get("earlier", []), {k: data[k] for k in ("cpu", "table", *TOTALS)}]


if __name__ == "__main__":
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    run(OUT)
    print(f"wrote {report(OUT, ROOT / 'docs')}")
