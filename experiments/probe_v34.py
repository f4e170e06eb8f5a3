"""Probe v34 (issue 13): four times the demos at the same epochs. The issue names too little
data and training as a cause (we had 12.5k frames, the anchors 90-110k frames at 100-150
epochs). Two halves of that were probed apart: probe v10's `bc-taut-x4` took 4x the
flights at the same 6000 steps (a quarter of the epochs) and flew 58% held-out; probe v13
took the shipped demos at twice the steps and flew 67% against 69% (its validation loss
had stopped falling). Here both move together, on seed 0:

  bc-wide-x4   the shipped policy's BC recipe (velocity-free labels from the 0.35 m expert,
               DART noise 0.15, cosine rate from 3e-4, batches of 64) on 400 `columns` +
               400 `cylinders` flights (collect seeds 0-3 of 100 each; seed 0 is the
               shipped demos) at 24000 steps: about the shipped BC's 24 epochs
  dagger-x4-it2  the shipped policy's DAgger round 1 (2 iterations of 30 learner flights
               on `cylinders`, +1 m per iteration, 1000 updates, relabelled at 0.35 m, the
               same seeds and scenes) from bc-wide-x4 on its demos
  dagger-x4-60  that round on probe v19's 60 scenes per suite row: the first 20 (they
               repeat its row above, evaluation being deterministic) and 40 fresh ones,
               beside probe v19's shipped policy and straight line on the same scenes
  dagger-x4-60-fenced  the same inside `toolkit fence` at the defaults (added after the
               verdicts, as the README flies the shipped policy fenced: probe v33)

Rules, set before the run: the lever counts if bc-wide-x4 flies >= 75% held-out (mean of
rows), above every BC on the 200 shipped flights so far (52-69%) and probe v15's 300
(72%, 71%); its round 1 is a candidate to replace the shipped policy (77% on these scenes)
if it flies >= 80% held-out here, to be checked on fresh scenes. The references are study
v5's `bc`, `dagger` and `shipped` arms on the same suite scenes (its records under
docs/study-v5). The shipped policy stays unless its round 1 also beats it on the fresh
scenes; on them, probe v27's rule to replace it asks >= 82% held-out and >= 90%
moved-start. No held-out shape is trained on.

    python -m experiments.probe_v34   # about 90 min on 2 cores; it resumes
"""

from __future__ import annotations

import tempfile
from dataclasses import replace
from pathlib import Path

from experiments import probe_v10, probe_v12, probe_v19, records
from experiments.probe_v7 import SEED
from experiments.probe_v13 import round_one, val_losses
from experiments.probes import probe_main
from experiments.results import (
    compute_spent,
    exit_faces,
    flight_rates,
    heldout_by_seed,
    heldout_mean,
    learner_success,
    left_bounds_line,
    minutes_line,
    pooled_table,
    probe_table,
    read_json,
    write_probe_docs,
)
from experiments.study import (
    ROOT,
    SUITES,
    Scale,
    collect_demos,
    dagger_rounds,
    demo_parts,
    evaluate,
)
from experiments.study import pretrain as run_pretrain
from toolkit.agents.ensemble import make_fenced
from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE

ARM, PARTS, STEPS = "bc-wide-x4", 4, 24000
DAGGER = "dagger-x4"
FRESH = "dagger-x4-60"  # the round on probe v19's 60 scenes per row
FENCED = "dagger-x4-60-fenced"  # ... inside `toolkit fence`, as the README flies the shipped one
RULE = 0.75  # held-out mean of rows that would make data + epochs the lever
CANDIDATE = 0.80  # ... and that would make its round 1 a candidate for the fresh scenes
SHIPS = (0.82, 0.90)  # probe v27's rule for a new shipped policy: fresh held-out, moved-start
STUDY = ROOT / "docs" / "study-v5"  # study v5's committed records: its bc and dagger arms
FIRST = "probe_v34_run1.json"  # the first run's docs: another machine, cut off after its BC


def run_probe(out: Path, s: Scale, workers: int) -> None:
    w = ["--workers", str(workers)]
    demos = x4_demos(out, s, w)
    evaluate(out, "straight", SEED, "straight", SUITES, s, workers)
    bc = run_pretrain(out, out / f"{ARM}-s{SEED}", demos, replace(s, bc_steps=steps(s)), SEED)
    evaluate(out, ARM, SEED, str(bc), SUITES, s, workers)
    c = probe_v12.chain_scale(s, (round_one(s),))
    run = dagger_rounds(out, bc, demos, c, SEED, w, name=DAGGER)
    evaluate(out, dagger_arm(s), SEED, str(run), SUITES, s, workers)
    wide = replace(s, eval_episodes=probe_v19.episodes(s))
    evaluate(out, FRESH, SEED, str(run), SUITES, wide, workers)
    fenced = out / f"{DAGGER}-fenced-run"
    if not (fenced / "config.json").exists():
        make_fenced(run, fenced, FENCE_MARGIN, FENCE_RATE)
    evaluate(out, FENCED, SEED, str(fenced), SUITES, wide, workers)


def x4_demos(out: Path, s: Scale, w: list[str]) -> Path:
    """The 400 `columns` + 400 `cylinders` DART flights (collect seeds 0-3), velocity-free
    labels from the 0.35 m expert, merged into out/demos-wide-x4."""
    labels = replace(s, velocity_gain=0.0, expert_margin=probe_v10.WIDE)
    parts = demo_parts(replace(s, demo_parts=PARTS))
    return collect_demos(out, "demos-wide-x4", parts, labels, w, prefix="demos-wide")


def steps(s: Scale) -> int:
    """24000 at full scale; the smoke scale keeps its own tiny count."""
    return STEPS if s.bc_steps == Scale.bc_steps else s.bc_steps


def dagger_arm(s: Scale) -> str:
    return f"{DAGGER}-it{s.rounds[0].iterations}"


def frames(demos: Path) -> int | None:
    info = demos / "meta" / "info.json"
    return read_json(info).get("total_frames") if info.exists() else None


def write_probe(out: Path, docs: Path, s: Scale) -> Path:
    arms, table = probe_table(out, ("straight", ARM, dagger_arm(s)))
    first = read_json(docs / FIRST)
    if ARM in first.get("arms", {}) and ARM in arms:  # beside this run's BC, in the table
        again = f"{ARM} (first run)"
        both = {**arms, again: first["arms"][ARM]}
        table = pooled_table(
            {a: both[a] for a in ("straight", ARM, again, dagger_arm(s)) if a in both}
        )
    held = {a: heldout_by_seed(out, a).get(SEED) for a in (ARM, dagger_arm(s))}
    with tempfile.TemporaryDirectory() as tmp:  # the store's layout is not eval's
        records.restore(STUDY, Path(tmp))
        study = {a: heldout_by_seed(Path(tmp), a) for a in ("bc", "dagger", "shipped")}
    v10, v15 = read_json(docs / "probe_v10.json"), read_json(docs / "probe_v15.json")
    n = frames(out / "demos-wide-x4")
    lines = [
        "# Probe v34: four times the demos at the same epochs",
        "",
        "Written by `python -m experiments.probe_v34` from a real run on a 2-core CPU.",
        "",
        f"`{ARM}` is the shipped policy's BC recipe (velocity-free labels from the "
        f"{probe_v10.WIDE} m expert, DART noise {s.noise}, cosine rate from {s.bc_lr}, "
        f"batches of 64, BC seed {SEED}) on {PARTS * s.demos_per_family} `columns` + "
        f"{PARTS * s.demos_per_family} `cylinders` flights ({n} frames) at {steps(s)} steps. "
        f"`{dagger_arm(s)}` is the shipped policy's DAgger round 1 (the same seeds and scenes) "
        f"from `{ARM}` on those demos. "
        f"Success, {s.eval_episodes} episodes per row (Wilson 95% interval). **Bold**: "
        "better than the obstacle-blind line on that row; *(≤ straight)*: not.",
        "",
        *table,
        "",
        "Held-out mean of rows on the same suite scenes, for reference:",
        "",
    ]
    what = {
        "bc": "200 flights, 6000 steps",
        "dagger": "that BC + one DAgger round",
        "shipped": "the shipped policy",
    }
    for arm, by_seed in study.items():
        cells = ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in sorted(by_seed.items()))
        lines.append(f"- study v5 `{arm}` ({what[arm]}): {cells}")
    for name, ref, whose in (
        (probe_v10.WIDE_ARM, v10.get("wide_by_seed", {}), "probe v10, 200 flights, 6000 steps"),
        ("bc-wide-forest", v15.get("heldout_by_seed", {}).get("bc-wide-forest", {}),
         "probe v15, 300 flights, 6000 steps"),
    ):  # fmt: skip
        cells = ", ".join(f"seed {k} {100 * x:.0f}%" for k, x in sorted(ref.items()))
        lines.append(f"- `{name}` ({whose}): {cells}")
    lines.append("")
    if "heldout" in first and held[ARM] is not None:
        lines += [f"`{ARM} (first run)` is the same command on another 2-core machine "
                  f"({first['frames']} demo frames against {n}; fp32 rounding differs there), "
                  f"cut off after its BC: {100 * first['heldout']:.0f}% held-out against this "
                  f"run's {100 * held[ARM]:.0f}%, so one seed's verdict spans the noise of a "
                  f"rerun. Its validation loss: best "
                  f"{first['losses'][ARM]['best_val_loss']:.4f} at step "
                  f"{first['losses'][ARM]['best_step']}.", ""]  # fmt: skip
    for arm, rule in ((ARM, RULE), (dagger_arm(s), CANDIDATE)):
        if held[arm] is not None:
            verdict = "passes" if held[arm] >= rule else "misses"
            lines.append(f"`{arm}` seed {SEED}: {100 * held[arm]:.0f}% held-out; it {verdict} "
                         f"the {100 * rule:.0f}% set before the run.")  # fmt: skip
    flights = learner_success(out, DAGGER, SEED, 1).get(1)
    shipped = read_json(docs / "probe_v11.json").get("learner_success", {}).get(str(SEED), {})
    if flights:
        ref = f" (the shipped policy's round 1: {flight_rates({1: shipped['1']})})" \
            if "1" in shipped else ""  # fmt: skip
        lines += ["", f"`{DAGGER}`'s learner-flight success per iteration on new training "
                  f"scenes: {flight_rates({1: flights})}{ref}."]  # fmt: skip
    loss = val_losses(out / f"{ARM}-s{SEED}")
    v33 = read_json(docs / "probe_v33.json").get("arms", {})  # the shipped policy fenced
    parts = {f"shipped-fenced ({p})": v33[f"fenced ({p})"] for p in ("seen", "fresh")
             if f"fenced ({p})" in v33}  # fmt: skip
    parts |= probe_v19.split(out, s, (FRESH, FENCED))
    v19 = read_json(docs / "probe_v19.json").get("arms", {})
    fresh = probe_v19.beside(parts, v19)
    if fresh:
        lines += ["", f"`{FRESH}` is `{dagger_arm(s)}` on the first {probe_v19.episodes(s)} "
                  f"scenes of every suite row: `(seen)` pools the first {probe_v19.seen(s)} "
                  "(the scenes of the table above), `(fresh)` the others; the straight line "
                  f"and the shipped policy flew the same scenes in probe v19. `{FENCED}` is "
                  f"the same inside `toolkit fence` (margin {FENCE_MARGIN} m, rate "
                  f"{FENCE_RATE}/s), `shipped-fenced` the shipped policy fenced likewise "
                  "(probe v33's `fenced`).", "", *fresh]  # fmt: skip
    means = {k: heldout_mean(p["rows"]) for k, p in {**v19, **parts}.items()}
    ships = None
    if f"{FRESH} (fresh)" in means and "shipped (fresh)" in means:
        pct = {k: f"{100 * x:.0f}%" for k, x in means.items()}
        fenced = (
            f"; fenced, {pct[f'{FENCED} (fresh)']} against {pct['shipped-fenced (fresh)']}"
            if {f"{FENCED} (fresh)", "shipped-fenced (fresh)"} <= pct.keys()
            else ""
        )
        lines.append(f"Held-out mean of rows on the fresh scenes: `{FRESH}` "
                     f"{pct[f'{FRESH} (fresh)']}, the shipped policy "
                     f"{pct['shipped (fresh)']}{fenced}.")  # fmt: skip
        moved = parts[f"{FRESH} (fresh)"]["rows"]["moved-start"]["success_rate"]
        ships = means[f"{FRESH} (fresh)"] >= SHIPS[0] and moved >= SHIPS[1]
        lines += ["", f"Probe v27's rule for replacing the shipped policy (set before probe "
                  f"v27's run, used by probe v32 too): at least {100 * SHIPS[0]:.0f}% fresh "
                  f"held-out and {100 * SHIPS[1]:.0f}% fresh moved-start. `{FRESH}` flies "
                  f"{pct[f'{FRESH} (fresh)']} and {100 * moved:.0f}%: it "
                  f"{'replaces' if ships else 'does not replace'} the shipped policy."]  # fmt: skip
    old = v10.get("losses", {}).get(probe_v10.WIDE_ARM)
    if m := loss:
        ref = f" The shipped demos' 6000-step BC: {old['val_loss']:.4f} (probe v10)." if old else ""
        lines += ["", f"Demo validation loss (MSE on held-back demo episodes; BC keeps the "
                  f"best weights): best {m['best_val_loss']:.4f} at step {m['best_step']} "
                  f"(training loss {m['train_loss_at_best']:.4f}; ran to step "
                  f"{m['last_step']} in {m['minutes']:g} min).{ref}"]  # fmt: skip
    lines += ["", "Failed flights that left the flight volume rather than hit an obstacle:", ""]
    lines += [f"- {a}: {left_bounds_line(p)}{probe_v12.faces(exit_faces(out, a))}"
              for a, p in arms.items() if a != "straight"]  # fmt: skip
    minutes = compute_spent(out)
    lines += ["", minutes_line(minutes, "Wall-clock minutes per kind of command")]
    held = {a: x for a, x in held.items() if x is not None}
    data = {"arms": arms, "fresh": parts, "frames": n, "heldout": held, "means": means,
            "rules": [RULE, CANDIDATE], "ships": ships,
            "losses": {ARM: loss} if loss else {}, "minutes": minutes}  # fmt: skip
    return write_probe_docs(docs, "probe_v34", lines, data)


def main() -> None:
    probe_main(__doc__, run_probe, write_probe, ROOT / "out" / "probe-v34")


if __name__ == "__main__":
    main()
