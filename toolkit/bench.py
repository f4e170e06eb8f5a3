"""`toolkit bench`: run the workloads in toolkit/benchmarks/ and print the ratio table."""

from __future__ import annotations

import importlib
import json

WORKLOADS = ("sim", "collect", "data", "agents", "eval")  # one benchmarks/bench_<name>.py each


def load_workload(name: str):
    """The workload module; part of the installed package, so no checkout is needed."""
    return importlib.import_module(f"toolkit.benchmarks.bench_{name}")


def run(only: str | None = None, quick: bool = False) -> list[dict]:
    rows = []
    for name in [only] if only else WORKLOADS:
        rows.extend(load_workload(name).run(quick=quick))
    return rows


def format_table(rows: list[dict]) -> str:
    lines = ["| benchmark | value | unit | target | met |", "|---|---:|---|---:|---|"]
    for r in rows:
        if "skipped" in r:
            lines.append(f"| {r['name']} | skipped | {r['unit']} | | {r['skipped']} |")
            continue
        target, ceiling = r.get("target"), r.get("max")
        if target is not None:
            goal, met = f">= {target}", "yes" if r["value"] >= target else "no"
        elif ceiling is not None:
            goal, met = f"<= {ceiling}", "yes" if r["value"] <= ceiling else "no"
        else:
            goal = met = ""
        small = r["unit"] == "ratio" or abs(r["value"]) < 100
        value = f"{r['value']:.3g}" if small else f"{r['value']:,.0f}"
        lines.append(f"| {r['name']} | {value} | {r['unit']} | {goal} | {met} |")
    return "\n".join(lines)


def to_json(rows: list[dict]) -> str:
    return json.dumps(rows, indent=2)
