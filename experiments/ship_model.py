"""Ship a trained run as a small pretrained policy under `models/NAME`.

Copies what `toolkit.agents.load_policy` needs (the actor's safetensors, the max-min
normalisation stats and the network config) and writes a model card with the run's
provenance and, when the study evaluated it, its success per suite row.

    python experiments/ship_model.py out/study/ours_s0 models/uav-cnn-gru-columns
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def ship(run: Path, dest: Path, evals: list[Path]) -> Path:
    from toolkit.agents.checkpoint import NORMALIZER, read_config
    from toolkit.agents.policy import load_policy

    load_policy(run)  # refuse anything that does not load
    config = read_config(run)
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("actor.safetensors", NORMALIZER):
        shutil.copyfile(run / name, dest / name)
    shipped = {
        "kind": config["kind"],
        "network": config["network"],
        "trained_from": {k: Path(config[k]).name for k in ("init", "dataset") if k in config},
        "training": {k: v for k, v in config.items() if k in ("online", "bc", "warmstart")},
    }
    (dest / "config.json").write_text(json.dumps(shipped, indent=2) + "\n")
    lines = [
        f"# {dest.name}",
        "",
        f"The CNN-GRU actor of run `{run.name}` ({config['kind']}), shipped so that",
        f"`toolkit eval --policy {dest.relative_to(ROOT) if dest.is_relative_to(ROOT) else dest}"
        " --suite heldout --episodes 20 --out eval/shipped` works right after setup.",
        "It takes 4 stacked 72x128 grayscale frames and the 9-d state (position, velocity, goal",
        "offset), max-min normalised with the stats stored here, and outputs a world-frame",
        "velocity command in [-1, 1]^3 (x 3 m/s).",
        "",
    ]
    rows = {}
    for d in evals:
        if (d / "results.json").exists():
            rows.update(json.loads((d / "results.json").read_text())["suites"])
    if rows:
        lines += ["| suite row | episodes | success | collision | SPL |", "|---|---|---|---|---|"]
        for row, s in sorted(rows.items()):
            lines.append(
                f"| {row} | {s['episodes']} | {100 * s['success_rate']:.0f}% | "
                f"{100 * s['collision_rate']:.0f}% | {s['spl']:.2f} |"
            )
        lines += ["", "Numbers from the results study (`docs/results.md`), raycast camera.", ""]
    (dest / "README.md").write_text("\n".join(lines))
    return dest


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run", type=Path)
    p.add_argument("dest", type=Path)
    p.add_argument("--evals", type=Path, nargs="*", default=None, help="its eval directories")
    args = p.parse_args()
    sys.path.insert(0, str(ROOT))
    evals = args.evals
    if evals is None:
        evals = sorted((args.run.parent / "eval").glob(f"{args.run.name}_*"))
    print(ship(args.run.resolve(), args.dest.resolve(), evals))


if __name__ == "__main__":
    main()
