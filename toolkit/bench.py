"""`toolkit bench`: run the workloads in benchmarks/ and print the ratio table."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

WORKLOADS = ("sim", "collect", "data", "agents", "eval")  # one benchmarks/bench_<name>.py each


def benchmarks_dir() -> Path:
    path = Path(__file__).resolve().parent.parent / "benchmarks"
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: benchmarks/ not found; run from a source checkout")
    return path


def load_workload(name: str):
    path = benchmarks_dir() / f"bench_{name}.py"
    spec = importlib.util.spec_from_file_location(f"bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
