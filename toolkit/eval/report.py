"""`toolkit report DIR...`: one markdown file plus PNGs from eval dirs and run dirs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from toolkit.agents.checkpoint import read_metrics
from toolkit.eval.metrics import FAILURES, iqm_with_ci, wilson_interval
from toolkit.utils.errors import ConfigError
from toolkit.utils.jsonio import read_json
from toolkit.utils.plotting import line_plot, pyplot


def _label(results: dict, path: Path) -> str:
    policy = results.get("policy", "?")
    return "expert" if policy == "expert" else Path(policy).name or path.name


def rate_cell(s: dict) -> str:
    """A success rate with its interval, as every results table writes it."""
    lo, hi = s["success_ci"]
    return f"{100 * s['success_rate']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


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
    # Beside the axes: with many arms, a legend inside hides the last row's bars.
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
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


def _strip_seeds(x):
    """A run config with what differs between seeds of one method removed."""
    if isinstance(x, dict):
        return {k: _strip_seeds(v) for k, v in x.items() if k not in ("seed", "init", "dataset")}
    if isinstance(x, list):
        return [_strip_seeds(v) for v in x]
    return x


def method_key(results: dict) -> str:
    policy = results.get("policy", "?")
    if policy == "expert":
        return "expert"
    try:
        config = json.loads((Path(policy) / "config.json").read_text())
    except (OSError, json.JSONDecodeError):
        return str(policy)
    return json.dumps(_strip_seeds(config), sort_keys=True)


def pool_rows(runs: list[dict[str, dict]]) -> dict[str, dict]:
    """Per-row summaries of several runs (row -> summary each) pooled over their episodes,
    with the Wilson 95% interval of the pooled success."""
    pooled = {}
    for row in sorted(set().union(*runs)) if runs else []:
        have = [run[row] for run in runs if row in run]
        n = sum(s["episodes"] for s in have)
        k = round(sum(s["success_rate"] * s["episodes"] for s in have))
        pooled[row] = {
            "episodes": n,
            "success_rate": k / n,
            "success_ci": list(wilson_interval(k, n)),
            "collision_rate": sum(s["collision_rate"] * s["episodes"] for s in have) / n,
            "spl": sum(s["spl"] * s["episodes"] for s in have) / n,
        }
        if all("failures" in s for s in have):  # results written before eval sorted them lack it
            kinds = [k for k in FAILURES if any(k in s["failures"] for s in have)]
            pooled[row]["failures"] = {k: sum(s["failures"].get(k, 0) for s in have) for k in kinds}
    return pooled


def failure_table(groups: list[dict], rows: list[str]) -> list[str]:
    """Markdown lines: per method and row, how its failed flights ended (FAILURES); empty
    when no method's results sorted them."""
    sorted_groups = [g for g in groups if any("failures" in s for s in g["pooled"].values())]
    if not sorted_groups:
        return []
    lines = [
        "## How flights failed",
        "",
        "Each failed flight by where it ended: against an obstacle (the ground included), out "
        "through a bound of the flight volume (ceiling, floor, sides, start end, far end), or "
        "out of time.",
        "",
        "| policy | " + " | ".join(rows) + " |",
        "|---|" + "---|" * len(rows),
    ]
    for g in sorted_groups:
        cells = []
        for row in rows:
            kinds = g["pooled"].get(row, {}).get("failures")
            cells.append(
                "" if kinds is None else ", ".join(f"{k} {n}" for k, n in kinds.items()) or "none"
            )
        lines.append(f"| {g['label']} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def group_methods(evals: list[tuple[Path, dict]]) -> list[dict]:
    """Eval dirs -> methods. A method's runs are its distinct policies; each run may be
    spread over several eval dirs (one per suite). Returns, per method, a label, the
    per-row summaries pooled over runs, and a runs x rows success matrix for the IQM."""
    groups: dict[str, dict] = {}
    for d, r in evals:
        g = groups.setdefault(method_key(r), {"label": _label(r, d), "runs": {}})
        g["runs"].setdefault(r.get("policy", str(d)), {}).update(r["suites"])
    out = []
    for g in groups.values():
        runs = list(g["runs"].values())
        rows = sorted(set().union(*runs))
        pooled = pool_rows(runs)
        common = [row for row in rows if all(row in run for run in runs)]
        scores = np.array([[run[row]["success_rate"] for row in common] for run in runs])
        label = g["label"] + (f" ({len(runs)} runs)" if len(runs) > 1 else "")
        out.append({"label": label, "pooled": pooled, "scores": scores})
    return out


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
            evals.append((d, read_json(d / "results.json")))
        elif (d / "config.json").exists():
            runs.append(d)
        else:
            raise ConfigError(
                f"{d}: neither an eval directory (results.json) nor a run (config.json)"
            )
    lines = ["# Report", ""]
    if evals:
        groups = group_methods(evals)
        labelled = [(g["label"], {"suites": g["pooled"]}) for g in groups]
        rows = sorted({row for _, r in labelled for row in r["suites"]})
        lines += [
            "## Policies x suites",
            "",
            "Success rate with its Wilson 95% interval (pooled over a method's runs), collision "
            "rate and SPL. Runs whose configs differ only in seeds are one method; the last "
            "column is the IQM of the per-run, per-row success rates with rliable's "
            "stratified-bootstrap 95% CI, which is only informative with several runs.",
            "",
            "| policy | " + " | ".join(rows) + " | IQM |",
            "|---|" + "---|" * (len(rows) + 1),
        ]
        for g in groups:
            cells = []
            for row in rows:
                s = g["pooled"].get(row)
                if s is None:
                    cells.append("")
                    continue
                cells.append(
                    f"{rate_cell(s)} coll {100 * s['collision_rate']:.0f}% SPL {s['spl']:.2f}"
                )
            iqm, (lo, hi) = iqm_with_ci(g["scores"], reps=1000)
            lines.append(
                f"| {g['label']} | "
                + " | ".join(cells)
                + f" | {100 * iqm:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}] |"
            )
        lines += [
            "",
            f"![success by suite]({bar_chart(labelled, out / 'success_bars.png').name})",
            "",
            *failure_table(groups, rows),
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
