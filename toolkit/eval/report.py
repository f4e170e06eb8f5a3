"""`toolkit report DIR...`: one markdown file plus PNGs from eval dirs and run dirs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from toolkit.agents.checkpoint import read_metrics
from toolkit.eval.metrics import iqm_with_ci
from toolkit.plotting import line_plot, pyplot


def _label(results: dict, path: Path) -> str:
    policy = results.get("policy", "?")
    return "expert" if policy == "expert" else Path(policy).name or path.name


def bar_chart(evals: list[tuple[str, dict]], path: Path) -> Path:
    """Success rate per policy and suite row, with the Wilson 95% intervals."""
    plt = pyplot()
    rows = sorted({row for _, r in evals for row in r["suites"]})
    width = 0.8 / max(len(evals), 1)
    fig, ax = plt.subplots(figsize=(max(6, 1.4 * len(rows) + 2), 3.8))
    for k, (label, r) in enumerate(evals):
        x = np.arange(len(rows)) + k * width
        rates = [r["suites"].get(row, {}).get("success_rate", np.nan) for row in rows]
        ci = [r["suites"][row]["success_ci"] if row in r["suites"] else (0.0, 0.0) for row in rows]
        # Clipped at 0: rounding can put a bound a hair inside the rate.
        lo = [
            max(rate - c[0], 0.0) if row in r["suites"] else 0.0
            for rate, c, row in zip(rates, ci, rows, strict=True)
        ]
        hi = [
            max(c[1] - rate, 0.0) if row in r["suites"] else 0.0
            for rate, c, row in zip(rates, ci, rows, strict=True)
        ]
        ax.bar(x, rates, width, yerr=[lo, hi], capsize=3, label=label)
    ax.set_xticks(
        np.arange(len(rows)) + width * (len(evals) - 1) / 2, rows, rotation=20, ha="right"
    )
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate (95% CI)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def learning_curve(run: Path, path: Path) -> Path | None:
    """Held-out success against env steps, with the step-0 (BC) level as a line."""
    rows = [r for r in read_metrics(run) if "eval_success" in r]
    if not rows:
        return None
    return line_plot(
        path,
        [([r["step"] for r in rows], [r["eval_success"] for r in rows], run.name)],
        "env steps",
        f"success on {rows[0].get('eval_family', 'eval')}",
        hline=(rows[0]["eval_success"], "at step 0 (BC level)"),
        ylim=(-0.05, 1.05),
    )


def _copy(src: Path, dst_dir: Path, prefix: str) -> str:
    dst = dst_dir / f"{prefix}_{src.name}"
    shutil.copyfile(src, dst)
    return dst.name


def report(dirs: list[str | Path], out: str | Path) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    evals, runs = [], []
    for d in map(Path, dirs):
        if (d / "results.json").exists():
            try:
                evals.append((d, json.loads((d / "results.json").read_text())))
            except json.JSONDecodeError as e:
                raise ValueError(f"{d}/results.json: corrupt JSON ({e})") from None
        elif (d / "config.json").exists():
            runs.append(d)
        else:
            raise ValueError(
                f"{d}: neither an eval directory (results.json) nor a run (config.json)"
            )
    lines = ["# Report", ""]
    if evals:
        # One table row per policy: its eval dirs (one per suite, say) are pooled.
        by_policy: dict[str, dict] = {}
        for d, r in evals:
            merged = by_policy.setdefault(_label(r, d), {"suites": {}})
            merged["suites"].update(r["suites"])
        labelled = list(by_policy.items())
        rows = sorted({row for _, r in labelled for row in r["suites"]})
        lines += [
            "## Policies x suites",
            "",
            "Success rate with its Wilson 95% interval, collision rate and SPL; "
            "last column the IQM "
            "of the per-row success rates with a stratified-bootstrap 95% CI (rliable), which "
            "resamples runs: it is only informative when the report pools several runs.",
            "",
            "| policy | " + " | ".join(rows) + " | IQM |",
            "|---|" + "---|" * (len(rows) + 1),
        ]
        for label, r in labelled:
            cells = []
            for row in rows:
                s = r["suites"].get(row)
                if s is None:
                    cells.append("")
                    continue
                lo, hi = s["success_ci"]
                cells.append(
                    f"{100 * s['success_rate']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}] "
                    f"coll {100 * s['collision_rate']:.0f}% SPL {s['spl']:.2f}"
                )
            rates = np.array(
                [[r["suites"][row]["success_rate"] for row in rows if row in r["suites"]]]
            )
            iqm, (lo, hi) = iqm_with_ci(rates, reps=1000)
            lines.append(
                f"| {label} | "
                + " | ".join(cells)
                + f" | {100 * iqm:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}] |"
            )
        lines += [
            "",
            f"![success by suite]({bar_chart(labelled, out / 'success_bars.png').name})",
            "",
        ]
        for d, r in evals:
            label = _label(r, d)
            lines += [f"### {label}: {d.name}", ""]
            for png in sorted(d.glob("trajectories_*.png"))[:6]:
                lines.append(f"![{png.stem}]({_copy(png, out, label)})")
            for gif in sorted(d.glob("video_*.gif"))[:3]:
                lines.append(f"![{gif.stem}]({_copy(gif, out, label)})")
            lines.append("")
    for run in runs:
        config = json.loads((run / "config.json").read_text())
        lines += [f"## Run {run.name} ({config.get('kind', '?')})", ""]
        for png in ("loss_curve.png", "calibration.png"):
            if (run / png).exists():
                lines.append(f"![{png}]({_copy(run / png, out, run.name)})")
        curve = learning_curve(run, out / f"{run.name}_learning_curve.png")
        if curve is not None:
            lines.append(f"![learning curve]({curve.name})")
        if (run / "calibration.json").exists():
            cal = json.loads((run / "calibration.json").read_text())
            lines.append(
                f"\nWarm-start calibration: mean Q {cal['mean_q']:.3f} against MC return "
                f"{cal['mean_mc_return']:.3f} on held-out demos "
                f"({100 * cal['calibration_error']:.1f}% off)."
            )
        lines += [
            "",
            "<details><summary>config</summary>",
            "",
            "```json",
            json.dumps(config, indent=2),
            "```",
            "",
            "</details>",
            "",
        ]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
