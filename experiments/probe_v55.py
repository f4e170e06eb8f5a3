"""Probe v55 (issue 13): probe v51's noisier flights and probe v50's L1 loss together. Each
alone never lost a paired seed and neither cleared the rule: L1 in the second cycle flew
+2.0 points pooled (probe v50), 400 more flights under DART noise 0.3 +1.8 (probe v51).
They act on different things, the labels' side-picking and the states the labels cover,
so their gains may add. On each seed:

  bc-l1-dart3  probe v44's `bc-bf16-sK` BC (the control's own weights), trained on for
               `bc-more`'s 8000 steps of 64 (cosine from 2e-4, the last step's weights,
               bf16) with `--loss l1` on study v6's 800 flights plus probe v51's 400

against probe v44's `bc-bf16`: the same 8000 steps from the same BC under MSE on the 800
alone. Both fly the first 60 scenes of every suite row: `(seen)` pools the first 20,
`(fresh)` the other 40. No held-out shape is trained on.

Decided before the run, on the fresh scenes: the two together are worth adopting if
`bc-l1-dart3` beats `bc-bf16` on the held-out mean of rows on at least two of the three
seeds and by at least 3 points pooled. Added after seed 2 ran and before seeds 0-1 did:
once adopted, the recipe replaces the shipped policy's by probe v40's rule, if it beats
the shipped recipe (probe v35's seeds, 84/84.5/85.5% fresh held-out) on at least two of
the three seeds and by at least 2 points pooled and its seed 0 flies probe v27's bar (82%
fresh held-out, 90% fresh moved-start); its seed-0 run would then be shipped.

    python -m experiments.probe_v55   # about 20 min per seed once probes v44 and v51 ran
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from experiments import probe_v40, probe_v44, probe_v45, probe_v46, probe_v51
from experiments.probe_v37 import LR, STEPS
from experiments.probes import probe_main
from experiments.results import read_json
from experiments.study import ROOT, Scale, collect_demos, demo_parts

ARM, BASE = "bc-l1-dart3", probe_v44.ARM
SEEDS = probe_v45.SEEDS
V44_OUT = probe_v45.V44_OUT
V51_OUT = ROOT / "out" / "probe-v51"


def run_probe(out: Path, s: Scale, workers: int, seeds: tuple[int, ...] = SEEDS) -> None:
    w = ["--workers", str(workers)]
    demos = collect_demos(probe_v44.STUDY_OUT, "demos", demo_parts(s), s, w)
    noisy = replace(s, noise=probe_v51.NOISE)
    new = collect_demos(V51_OUT, "demos-dart3", probe_v45.NEW_PARTS, noisy, w, prefix="dart3")
    probe_v45.train_on_more_flights(out, s, workers, seeds, ARM, demos, new, "--loss", "l1")


def write_probe(out: Path, docs: Path, s: Scale, base_out: Path = V44_OUT) -> Path:
    losses = probe_v46.flown_losses(((ARM, out), (BASE, base_out)))
    head = [
        "# Probe v55: the noisier flights and the L1 loss together",
        "",
        "Written by `python -m experiments.probe_v55` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is probe v44's `{BASE}-sK` BC on each seed (the control's own weights), "
        f"trained on for {STEPS} steps of 64 (cosine from {LR:g}, the last step's weights, "
        "bf16) with `--loss l1` (probe v50's) on study v6's 800 flights plus probe v51's 400 "
        f"under DART noise {probe_v51.NOISE:g}; `{BASE}` is the same steps under MSE on the "
        "800 alone. The last logged loss of each run (training, the L1 for "
        f"`{ARM}`; validation, the MSE for both, on each run's own split): "
        f"{probe_v46.loss_text(losses)}.",
    ]
    v19 = read_json(docs / "probe_v19.json").get("arms", {})

    def ships(parts: dict, seeds: list[int], adds: dict | None) -> tuple[dict, list[str]]:
        if not (adds and adds["adopt"]):
            return {}, []
        verdict, lines = probe_v40.ship_check(parts, ARM, docs, seeds, v19, "seeds 0-1 ran")
        return {"ships": verdict}, lines

    return probe_v45.write_beside(out, docs, s, ARM, "probe_v55", head, "the two together",
                                  "l1_dart3", base_out, {"last_loss": losses},
                                  then=ships)  # fmt: skip


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v55", SEEDS, scale="v6")


if __name__ == "__main__":
    main()
