"""Ship a trained run as a small pretrained policy under `models/NAME`.

Copies what `toolkit.agents.load_policy` needs (the actor's safetensors, the max-min
normalisation stats and the network config) and writes a model card with the run's
provenance and, when the study evaluated it, its success per suite row.

    python -m experiments.ship_model out/study-v2-full/bc-s0 models/uav-cnn-gru-cylinders \
        --evals out/study-v2-full/eval/bc-0/* --baseline out/study-v2-full/eval/straight-0/*
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import tempfile
from pathlib import Path

from toolkit.sim.drone import MAX_SPEED

ROOT = Path(__file__).resolve().parents[1]
# The fixed scenes whose outcomes the card records and tests/test_models.py replays.
CHECK = {"suite": "heldout", "episodes": 1, "max_episode_steps": 300}
CHECK_FIELDS = ("row", "scene", "success", "collision", "steps")


def dataset_sha256(root: Path) -> str:
    """Content hash of a LeRobot dataset: its data files and meta/info.json, by path."""
    h = hashlib.sha256()
    for f in sorted([*(root / "data").rglob("*.parquet"), root / "meta" / "info.json"]):
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def config_sha256(config: dict) -> str:
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def check_episodes(policy: Path) -> list[dict]:
    """The policy's outcomes on the CHECK scenes (deterministic: fixed scenes, no noise)."""
    from toolkit.eval.runner import EvalConfig, evaluate

    with tempfile.TemporaryDirectory() as where:
        report = evaluate(EvalConfig(policy=str(policy), videos=False, **CHECK), where, False)
    return [
        {**{k: e[k] for k in CHECK_FIELDS}, "return": round(e["return"], 3)}
        for e in report["episodes"]
    ]


def training_data(run: Path, config: dict) -> Path:
    """The dataset the run's weights were last trained on: a DAgger run's final aggregate."""
    if config["kind"] == "dagger":
        return run / f"iter-{config['dagger']['iterations']}" / "aggregate"
    return Path(config["dataset"])


def lineage(run: Path) -> list[dict]:
    """The chain of runs that the weights come from, first to last, following `init`; a
    shipped model on the way (a run that went on from one) adds the chain its card records."""
    from toolkit.agents.checkpoint import read_config

    chain = []
    while run is not None and (run / "config.json").exists():
        if (run / "provenance.json").exists():
            chain += json.loads((run / "provenance.json").read_text())["lineage"][::-1]
            break
        config = read_config(run)
        step = {"run": run.name, "kind": config["kind"], "dataset": Path(config["dataset"]).name}
        if config["kind"] == "dagger":
            d = config["dagger"]
            step.update({k: d[k] for k in ("iterations", "episodes", "fallback_step")})
            step["velocity_gain"] = d.get("velocity_gain")
        chain.append(step)
        run = Path(config["init"]) if "init" in config else None
    return chain[::-1]


def _rows(evals: list[Path]) -> dict:
    rows = {}
    for d in evals:
        if (d / "results.json").exists():
            rows.update(json.loads((d / "results.json").read_text())["suites"])
    return rows


def ship(
    run: Path,
    dest: Path,
    evals: list[Path],
    baseline: list[Path] = (),
    source: str = "the results study (`docs/results.md`)",
    note: str = "",
) -> Path:
    from toolkit.agents.checkpoint import NORMALIZER, read_config
    from toolkit.agents.policy import load_policy

    load_policy(run)  # refuse anything that does not load
    config = read_config(run)
    chain = lineage(run)  # before dest is written: the run may go on from dest's model
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("actor.safetensors", NORMALIZER):
        shutil.copyfile(run / name, dest / name)
    shipped = {
        "kind": config["kind"],
        "network": config["network"],
        "trained_from": {k: Path(config[k]).name for k in ("init", "dataset") if k in config},
        "training": {
            k: v for k, v in config.items() if k in ("online", "bc", "warmstart", "dagger")
        },
    }
    (dest / "config.json").write_text(json.dumps(shipped, indent=2) + "\n")
    data = training_data(run, config)
    provenance = {
        "run": run.name,
        "run_config_sha256": config_sha256(config),
        "dataset": data.name if data.name != "aggregate" else str(data.relative_to(run.parent)),
        "dataset_sha256": dataset_sha256(data),
        "lineage": chain,
        "check": {"eval": CHECK, "episodes": check_episodes(dest)},
    }
    (dest / "provenance.json").write_text(json.dumps(provenance, indent=2) + "\n")
    lines = [
        f"# {dest.name}",
        "",
        f"The CNN-GRU actor of run `{run.name}` ({config['kind']}), shipped so that",
        f"`toolkit eval --policy {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}"
        " --suite heldout --episodes 20 --out eval/shipped` works right after setup.",
        "It takes 4 stacked 72x128 grayscale frames and the 9-d state (position, velocity, goal",
        "offset), max-min normalised with the stats stored here, and outputs a world-frame",
        f"velocity command in [-1, 1]^3 (x {MAX_SPEED:g} m/s).",
        "",
    ]
    if len(chain) > 1:
        lines += ["How it was trained, first to last:", ""]
        for step in chain:
            extra = ""
            if step["kind"] == "dagger":
                extra = (
                    f": {step['iterations']} iterations of {step['episodes']} learner flights,"
                    f" fallback radius +{step['fallback_step']:g} m per iteration, expert"
                    f" velocity gain {step['velocity_gain']}"
                )
            lines.append(f"- `{step['run']}` ({step['kind']} on `{step['dataset']}`){extra}")
        lines.append("")
    rows, straight = _rows(evals), _rows(list(baseline))
    if rows:
        lines += [
            "| suite row | episodes | success | collision | SPL | straight line, same scenes |",
            "|---|---|---|---|---|---|",
        ]
        for row, s in sorted(rows.items()):
            base = f"{100 * straight[row]['success_rate']:.0f}%" if row in straight else ""
            lines.append(
                f"| {row} | {s['episodes']} | {100 * s['success_rate']:.0f}% | "
                f"{100 * s['collision_rate']:.0f}% | {s['spl']:.2f} | {base} |"
            )
        lines += ["", f"Numbers from {source}, raycast camera, 20 episodes per row.", ""]
    if note:
        lines += [note, ""]
    lines += [
        "## Provenance",
        "",
        f"- run config sha256: `{provenance['run_config_sha256']}`",
        f"- training data `{provenance['dataset']}` sha256: `{provenance['dataset_sha256']}`",
        f"- `provenance.json` records its outcomes on the first {CHECK['suite']} scene of each",
        "  row; `tests/test_models.py` replays them.",
        "",
    ]
    (dest / "README.md").write_text("\n".join(lines))
    return dest


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("dest", type=Path)
    p.add_argument("--evals", type=Path, nargs="*", default=None, help="its eval directories")
    p.add_argument(
        "--baseline", type=Path, nargs="*", default=(), help="the straight line's, same suites"
    )
    p.add_argument("--source", default="the results study (`docs/results.md`)")
    p.add_argument("--note", default="", help="a paragraph for the card, after its numbers")
    args = p.parse_args()
    evals = args.evals
    if evals is None:
        evals = sorted((args.run.parent / "eval").glob(f"{args.run.name}_*"))
    run, dest = args.run.resolve(), args.dest.resolve()
    print(ship(run, dest, evals, args.baseline, args.source, args.note))


if __name__ == "__main__":
    main()
