"""What a collection's dataset card says: where its scenes, flights, labels and frames came
from, and how the expert did."""

from __future__ import annotations

from toolkit.collect.planner import PlannerConfig


def card_rows(cfg, result: dict) -> dict[str, str]:
    """The dataset card's rows for collection `cfg` (a CollectConfig) and its `result`."""
    source = (
        f"scene directory `{cfg.scenes}` (digest {cfg.scene_digest})"
        if cfg.scenes
        else f"family `{cfg.family}`"
    )
    if cfg.endpoint_height is not None:
        source += ", start and goal heights {:g}-{:g} m".format(*cfg.endpoint_height)
    outcomes = ", ".join(f"{n} {k}" for k, n in result["outcomes"].items())
    pilot = "the expert" if cfg.learner is None else f"the learner `{cfg.learner}` (DAgger)"
    return {
        "scenes": source,
        "seed": f"{cfg.seed} (episode i uses `SeedSequence({cfg.seed}, spawn_key=(i,))`)",
        "planner": f"OMPL `{cfg.planner}`, probe radius = drone radius + "
        f"{cfg.expert_margin} m"
        + ("" if cfg.expert_margin == PlannerConfig.margin else " (default where no path)"),
        "flown by": pilot
        + (f", executed-command noise {cfg.action_noise}" if cfg.action_noise else ""),
        "expert labels": f"velocity-error gain {cfg.velocity_gain}"
        + (f", slower within {cfg.expert_slow} m of obstacles" if cfg.expert_slow else ""),
        "camera": f"`{cfg.camera}`, 72x128 "
        + ("inverse depth (127.5 / z)" if cfg.image == "depth" else "grayscale")
        + f", {cfg.hfov_deg:g} degrees across, "
        + ("turned toward the commanded velocity" if cfg.yaw == "velocity" else "facing the goal"),
        "episodes": f"{result['episodes']} recorded, {result['frames']} frames",
        "attempts": f"{result['attempts']}: {outcomes}",
        "expert success": f"{100 * result['expert_success']:.1f}% of planned flights",
        "failures": "kept and flagged by next.success = false" if cfg.keep_failures else "dropped",
    }
