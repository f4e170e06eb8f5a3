"""The single `toolkit` command. Bad input exits with status 2 and one line on stderr."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from toolkit.sim.drone import FENCE_MARGIN, FENCE_RATE, YAWS
from toolkit.utils.flags import add_flags, from_flags


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage dump
        self.exit(2, f"{self.prog}: error: {message}\n")


class UsageError(Exception):
    """Bad input from the command line: reported in one line, exit status 2."""


# The config fields that `finetune` and `scratch` expose as flags (defaults from the config).
ONLINE_FLAGS = (
    "env_steps",
    "family",
    "eval_family",
    "eval_every",
    "eval_episodes",
    "noise",
    "noise_sigma",
    "camera",
    "max_episode_steps",
    "seed",
    "end_to_end",
)
ONLINE_DEMO_FLAGS = ("demo_ratio", "actor_warmup")
DDPG_FLAGS = ("batch_size", "actor_lr")
DDPG_DEMO_FLAGS = (*DDPG_FLAGS, "bc_weight", "anchor_weight")
BC_FLAGS = (
    "steps",
    "batch_size",
    "lr",
    "window",
    "precision",
    "augment",
    "schedule",
    "keep",
    "dodge_weight",
    "mirror",
    "loss",
)
COLLECT_FLAGS = (
    "family",
    "workers",
    "seed",
    "planner",
    "camera",
    "keep_failures",
    "block_size",
    "action_noise",
    "image",
    "hfov_deg",
    "yaw",
    "velocity_gain",
    "expert_margin",
    "expert_slow",
)
EVAL_FLAGS = (
    "workers",
    "camera",
    "max_episode_steps",
    "videos",
    "expert_margin",
    "velocity_gain",
    "expert_labels",
)
DAGGER_FLAGS = (
    "iterations",
    "episodes",
    "fallback_step",
    "family",
    "eval_episodes",
    "workers",
    "seed",
    "velocity_gain",
    "expert_margin",
    "expert_slow",
    "fenced_rollouts",
)
DEMO_FLAGS = (
    "expert_episodes",
    "bc_steps",
    "warmstart_steps",
    "finetune_steps",
    "eval_episodes",
    "max_episode_steps",
    "workers",
    "shipped_episodes",
)
# Subcommands whose --out is a directory they create and write into.
DIR_OUT = (
    "collect",
    "pretrain",
    "warmstart",
    "finetune",
    "scratch",
    "dagger",
    "ensemble",
    "steer",
    "fence",
    "eval",
    "report",
    "demo",
)
# Flags whose names are not their config field's.
FLAG_OF_FIELD = {"mc_lower_bound": "--no-mc-bound", "use_gru": "--no-gru"}


def check_out_dir(out: Path) -> None:
    """--out must be a directory this process can create and write, checked before work
    starts (so the user sees one line, not an OSError deep inside lerobot)."""
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out}: exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {out}: cannot create it ({e.strerror})") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise UsageError(f"--out {out}: not writable")


def flag_message(message: str) -> str:
    """A library message names `SomeConfig.field`; the user typed `--field`."""
    import re

    def flag(m: re.Match) -> str:
        return FLAG_OF_FIELD.get(m.group(1), "--" + m.group(1).replace("_", "-"))

    return re.sub(r"\b[A-Z]\w*(?:Config|Sizes)\.(\w+)", flag, message)


def _nonneg_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _positive_int(text: str) -> int:
    value = _nonneg_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("expected a positive integer, got 0")
    return value


def _channels(text: str) -> tuple[int, ...]:
    try:
        return tuple(_positive_int(part) for part in text.split(","))
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated positive widths such as 16,32,32,64, got {text!r}"
        ) from None


def build_parser() -> argparse.ArgumentParser:
    from toolkit.bench import WORKLOADS
    from toolkit.collect.planner import PLANNERS
    from toolkit.eval.suites import SUITES
    from toolkit.sim.camera import CAMERAS, DEFAULT_CAMERA, IMAGES
    from toolkit.sim.families import FAMILIES, TRAIN_FAMILIES
    from toolkit.utils.backends import BACKENDS, DEFAULT_BACKEND

    p = _Parser(prog="toolkit", description="UAV obstacle-avoidance toolkit")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    scene = sub.add_parser("scene", help="sample and draw scene specs")
    scene_sub = scene.add_subparsers(dest="scene_command", required=True, parser_class=_Parser)
    sample = scene_sub.add_parser("sample", help="write a sampled scene spec")
    sample.add_argument("--family", required=True, choices=FAMILIES)
    sample.add_argument("--seed", type=_nonneg_int, default=0)
    sample.add_argument("--out", required=True, type=Path)
    show = scene_sub.add_parser("show", help="draw a spec's top-down and side views")
    show.add_argument("spec", type=Path)
    show.add_argument("--out", required=True, type=Path)

    def backend_args(p) -> None:
        p.add_argument(
            "--backend",
            default=DEFAULT_BACKEND,
            choices=BACKENDS,
            help="local processes (default) or Ray tasks: pip install 'uav-toolkit[ray]'",
        )
        p.add_argument(
            "--ray-address", help="an existing cluster (ray start --head); default: start one"
        )

    collect = sub.add_parser("collect", help="record expert flights as a LeRobot v3 dataset")
    from toolkit.collect.collector import CollectConfig

    collect.add_argument("--episodes", required=True, type=int)
    collect.add_argument("--out", required=True, type=Path)
    collect.add_argument(
        "--scenes", type=Path, help="a directory of scene specs instead of --family"
    )
    collect.add_argument(
        "--endpoint-height", type=float, nargs=2, metavar=("LOW", "HIGH"),
        help="m: draw start and goal heights from [LOW, HIGH] (the top held 1 m under the "
        "ceiling) instead of the family's 1-2.5 m",
    )  # fmt: skip
    add_flags(
        collect,
        CollectConfig(episodes=1),
        COLLECT_FLAGS,
        choices={
            "family": FAMILIES,
            "planner": PLANNERS,
            "camera": CAMERAS,
            "image": IMAGES,
            "yaw": YAWS,
        },
        helps={
            "keep_failures": "keep crashed flights, flagged",
            "hfov_deg": "the camera's horizontal field of view, degrees (the policy trained "
            "on these frames sees through the same camera)",
            "yaw": "goal: the camera faces the goal, held (the paper's); velocity: it turns "
            "toward the commanded velocity (the policy trained on these frames flies so too)",
            "block_size": "attempts per crash-safe shard",
            "action_noise": "std of Gaussian noise added to the executed command (DART); "
            "labels stay clean",
            "velocity_gain": "the expert label's velocity-error term: 0.5 suits BC, 0 suits "
            "DAgger (use the same value for its demos and `toolkit dagger`)",
            "expert_margin": "m beyond the drone's radius that the expert's plan keeps from "
            "obstacles (its lines of sight 0.08 m less; the default where no path)",
            "expert_slow": "m of gap to the nearest obstacle under which the expert's speed "
            "scales down (to 0.4 of it at contact); 0: it never slows",
        },
    )
    backend_args(collect)

    dataset = sub.add_parser("dataset", help="inspect, check, merge and convert datasets")
    dsub = dataset.add_subparsers(dest="dataset_command", required=True, parser_class=_Parser)
    d_info = dsub.add_parser("info", help="episodes, frames, expert success, families, stats")
    d_info.add_argument("dir", type=Path)
    d_info.add_argument("--json", action="store_true")
    dsub.add_parser("validate", help="schema, lerobot loads it, counts, scenes").add_argument(
        "dir", type=Path
    )
    d_merge = dsub.add_parser("merge", help="concatenate datasets (lerobot aggregate)")
    d_merge.add_argument("out", type=Path)
    d_merge.add_argument("dirs", type=Path, nargs="+")
    d_export = dsub.add_parser("export", help="write HDF5 (robomimic) or a Minari dataset")
    d_export.add_argument("dir", type=Path)
    d_export.add_argument("out", type=Path)
    d_export.add_argument("--format", required=True, choices=("robomimic", "minari"))
    d_import = dsub.add_parser("import", help="a robomimic-layout HDF5 back to LeRobot v3")
    d_import.add_argument("input", type=Path)
    d_import.add_argument("out_dir", type=Path)

    def bc_args(p, d) -> None:
        from toolkit.agents.bc import KEEPS, PRECISIONS, SCHEDULES
        from toolkit.agents.losses import LOSSES

        add_flags(
            p,
            d,
            BC_FLAGS,
            choices={"precision": PRECISIONS, "schedule": SCHEDULES, "keep": KEEPS, "loss": LOSSES},
            helps={
                "steps": "updates",
                "window": "frames per window; 0: per sample",
                "augment": "brightness/contrast/noise/shifts",
                "schedule": "learning rate",
                "keep": "weights: best validation loss or the last step",
                "dodge_weight": "k: samples weigh 1 + k x their label's part across the goal",
                "mirror": "reflect half the samples left-right (frames, y of state and label)",
                "loss": "per action axis: mse fits the labels' mean, l1 their median",
            },
        )

    pre = sub.add_parser("pretrain", help="behaviour-clone the expert into the CNN-GRU actor")
    pre.add_argument("--dataset", required=True, type=Path)
    pre.add_argument("--out", required=True, type=Path)
    pre.add_argument("--no-gru", action="store_true", help="frames as channels (the ablation)")
    pre.add_argument(
        "--modes",
        type=int,
        default=1,
        help="action hypotheses with a score each (relaxed winner-takes-all); 1: one MSE output",
    )
    from toolkit.agents.configuration import NetworkConfig
    from toolkit.agents.frames import FRAMES

    widths = ",".join(map(str, NetworkConfig().channels))
    pre.add_argument(
        "--channels",
        type=_channels,
        default=None,
        metavar="C1,C2,...",
        help=f"the frame CNN's conv widths, each with stride 2 (default {widths})",
    )
    pre.add_argument(
        "--frame",
        choices=FRAMES,
        default=None,
        help="the state and action's frame: world (default), or turned to the velocity's "
        "heading, near a --yaw velocity camera's",
    )
    pre.add_argument(
        "--init", type=Path, default=None, help="continue from this run's weights and normaliser"
    )
    pre.add_argument(
        "--depth-aux",
        type=Path,
        default=None,
        metavar="DEPTH_DATASET",
        help="a depth collection of the same flights: a head on the CNN learns their depth",
    )
    pre.add_argument("--depth-weight", type=float, default=1.0, help="the depth head's loss weight")
    from toolkit.agents.bc import BCConfig

    bc_args(pre, BCConfig())
    add_flags(pre, BCConfig(), ("seed",))

    warm = sub.add_parser("warmstart", help="fit a critic to the BC actor on demo transitions")
    warm.add_argument("--dataset", required=True, type=Path)
    warm.add_argument("--init", required=True, type=Path, help="a `toolkit pretrain` run")
    warm.add_argument("--out", required=True, type=Path)
    from toolkit.agents.warmstart import WarmstartConfig

    add_flags(warm, WarmstartConfig(), ("steps", "seed"))
    warm.add_argument(
        "--no-mc-bound", action="store_true", help="plain TD targets, no MC lower bound"
    )
    warm.add_argument(
        "--critic-layernorm", action="store_true", help="LayerNorm in the critic's head"
    )

    def online_args(p, with_demos: bool) -> None:
        from toolkit.agents.ddpg import DDPGConfig
        from toolkit.agents.online import NOISES, OnlineConfig

        p.add_argument("--out", required=True, type=Path)
        names = ONLINE_FLAGS + (ONLINE_DEMO_FLAGS if with_demos else ())
        add_flags(
            p,
            OnlineConfig(),
            names,
            choices={
                "family": FAMILIES,
                "eval_family": FAMILIES,
                "noise": NOISES,
                "camera": CAMERAS,
            },
            helps={
                "camera": "as the demos were rendered",
                "end_to_end": "train the frame encoders too (slow on a CPU; frames in replay)",
            },
        )
        add_flags(p, DDPGConfig(), DDPG_DEMO_FLAGS if with_demos else DDPG_FLAGS)

    fine = sub.add_parser("finetune", help="online DDPG from a warm-started run, with demos")
    fine.add_argument(
        "--init",
        required=True,
        type=Path,
        help="a `toolkit warmstart` run (a `toolkit pretrain` run starts the critic fresh)",
    )
    fine.add_argument("--dataset", required=True, type=Path)
    online_args(fine, True)
    scr = sub.add_parser("scratch", help="the paper's DDPG from random initialisation")
    online_args(scr, False)
    scr.add_argument("--no-gru", action="store_true", help="frames as channels (the ablation)")
    scr.add_argument(
        "--critic-layernorm", action="store_true", help="LayerNorm in the critic's head"
    )

    dag = sub.add_parser("dagger", help="the learner flies, the expert relabels, retrain")
    from toolkit.agents.dagger import DaggerConfig

    dd = DaggerConfig()
    dag.add_argument("--init", required=True, type=Path, help="a `toolkit pretrain` run")
    dag.add_argument("--dataset", required=True, type=Path, help="the demos it was trained on")
    dag.add_argument("--out", required=True, type=Path)
    add_flags(
        dag,
        dd,
        DAGGER_FLAGS,
        choices={"family": TRAIN_FAMILIES},
        helps={
            "episodes": "learner flights per iteration",
            "velocity_gain": "the relabelling expert's, as the demos were collected with",
            "expert_margin": "the relabelling expert's, as the demos were collected with",
            "expert_slow": "the relabelling expert's, as the demos were collected with",
            "fenced_rollouts": "the learner flies inside `toolkit fence`'s defaults",
        },
    )
    bc_args(dag, dd.bc)
    backend_args(dag)

    ens = sub.add_parser("ensemble", help="several runs as one policy: their mean command")
    ens.add_argument("runs", type=Path, nargs="+", help="pretrain or dagger runs, or models/")
    ens.add_argument("--out", required=True, type=Path)

    st = sub.add_parser("steer", help="a run whose commands steer G times as hard across the goal")
    st.add_argument("run", type=Path, help="a pretrain or dagger run, or models/")
    st.add_argument("--gain", required=True, type=float, help="the sideways part's factor")
    st.add_argument("--out", required=True, type=Path)

    fe = sub.add_parser("fence", help="a run whose commands never fly it out of the scene's bounds")
    fe.add_argument("run", type=Path, help="a pretrain or dagger run, or models/")
    fe.add_argument("--margin", type=float, default=FENCE_MARGIN, help="m short of each face")
    fe.add_argument("--rate", type=float, default=FENCE_RATE, help="1/s: speed per metre left")
    fe.add_argument("--out", required=True, type=Path)

    ev = sub.add_parser("eval", help="roll a policy out over a suite or a scene directory")
    ev.add_argument(
        "--policy", required=True, help="a run directory, 'expert' or 'straight' (obstacle-blind)"
    )
    where = ev.add_mutually_exclusive_group(required=True)
    where.add_argument("--suite", choices=SUITES)
    where.add_argument("--scenes", type=Path)
    ev.add_argument("--episodes", type=_positive_int, required=True, help="per suite row")
    ev.add_argument("--out", required=True, type=Path)
    from toolkit.eval.runner import EvalConfig

    add_flags(
        ev,
        EvalConfig(policy="straight", episodes=1, suite=SUITES[0]),
        EVAL_FLAGS,
        choices={"camera": CAMERAS},
        helps={
            "videos": "a GIF of each row's first episode",
            "expert_margin": "the expert's (--policy expert, --expert-labels): m beyond the "
            "drone's radius that it plans with, as `collect --expert-margin`",
            "velocity_gain": "the expert's velocity-error term, as `collect --velocity-gain`",
            "expert_labels": "record the expert's label at every visited state (labels.json) "
            "and its MSE to the flown action",
        },
    )
    backend_args(ev)

    rep = sub.add_parser("report", help="markdown + PNG figures from eval and run directories")
    rep.add_argument("dirs", type=Path, nargs="+")
    rep.add_argument("--out", type=Path, default=Path("report"))

    bench = sub.add_parser("bench", help="print the performance ratio table")
    bench.add_argument("--json", action="store_true", help="print JSON rows instead of a table")
    bench.add_argument("--only", choices=WORKLOADS)
    bench.add_argument("--quick", action="store_true", help="short windows, for smoke runs")

    demo = sub.add_parser("demo", help="run the pipeline at small scale")
    demo.add_argument("--out", type=Path, default=Path("out/demo"))
    demo.add_argument("--seed", type=_nonneg_int, default=0)
    demo.add_argument("--camera", choices=CAMERAS, default=DEFAULT_CAMERA)
    from toolkit.demo import DemoSizes

    add_flags(
        demo,
        DemoSizes(),
        DEMO_FLAGS,
        helps={
            "bc_steps": "0 skips training",
            "eval_episodes": "per suite row",
            "shipped_episodes": "per held-out row; 0 skips",
        },
    )
    return p


def _scene(args) -> None:
    from toolkit.sim.draw import plot_scene
    from toolkit.sim.families import sample_scene
    from toolkit.sim.scene import Scene

    if args.scene_command == "sample":
        scene = sample_scene(args.family, args.seed)
        scene.save(args.out)
        print(f"wrote {args.out} ({scene.name}, {len(scene.obstacles)} obstacles)")
    else:
        if args.out.suffix.lower() != ".png":
            raise UsageError(f"--out must end in .png, got {args.out}")
        scene = Scene.load(args.spec)
        plot_scene(scene, args.out)
        print(f"wrote {args.out}")


def _collect(args) -> None:
    from toolkit.collect.collector import CollectConfig, collect

    if args.episodes <= 0:
        raise UsageError(f"--episodes must be a positive integer, got {args.episodes}")
    cfg = from_flags(
        CollectConfig,
        args,
        COLLECT_FLAGS,
        episodes=args.episodes,
        scenes=str(args.scenes) if args.scenes else None,
        endpoint_height=tuple(args.endpoint_height) if args.endpoint_height else None,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    result = collect(cfg, args.out)
    o = result["outcomes"]
    print(
        f"{args.out}: {result['episodes']} episodes, {result['frames']} frames; "
        f"expert success {100 * result['expert_success']:.1f}% "
        f"({o['crash']} crash, {o['timeout']} timeout, {o['unsolvable']} unsolvable)"
    )


def _dataset(args) -> None:
    from toolkit.datasets import hdf5, tools

    if args.dataset_command == "info":
        result = tools.info(args.dir)
        if args.json:
            print(json.dumps(result, indent=2))
            return
        print(
            f"{result['root']}: {result['episodes']} episodes, {result['frames']} frames at "
            f"{result['fps']} fps; expert success {100 * result['expert_success']:.1f}%"
        )
        print("families: " + ", ".join(f"{k} ({v})" for k, v in sorted(result["families"].items())))
        length = result["episode_length"]
        print(f"episode length: {length['min']}-{length['max']} (mean {length['mean']:.1f})")
        yaw = "turning toward the commanded velocity" if result["yaw"] == "velocity" else "held"
        print(f"frames: {result['image']}, {result['hfov_deg']:g} degrees across, yaw {yaw}")
        for key, st in result["stats"].items():
            if key == "observation.images.front":
                print(f"{key}: min {st['min']} max {st['max']} mean {st['mean']:.3f}")
            else:
                fmt = lambda v: "[" + ", ".join(f"{x:.2f}" for x in v) + "]"  # noqa: E731
                print(f"{key}: min {fmt(st['min'])} max {fmt(st['max'])} mean {fmt(st['mean'])}")
    elif args.dataset_command == "validate":
        result = tools.validate(args.dir)
        print(f"{args.dir}: valid ({result['episodes']} episodes, {result['frames']} frames)")
    elif args.dataset_command == "merge":
        result = tools.merge(args.out, args.dirs)
        print(f"{args.out}: merged {len(args.dirs)} datasets, {result['episodes']} episodes")
    elif args.dataset_command == "export":
        if args.format == "robomimic":
            result = hdf5.export_robomimic(args.dir, args.out)
            print(f"{args.out}: {result['episodes']} demos, {result['frames']} samples (robomimic)")
        else:
            result = hdf5.export_minari(args.dir, args.out)
            print(
                f"{args.out}: Minari dataset {result['dataset_id']!r}; read it with "
                f"MINARI_DATASETS_PATH={args.out} minari.load_dataset({result['dataset_id']!r})"
            )
    else:
        result = hdf5.import_robomimic(args.input, args.out_dir)
        print(f"{args.out_dir}: imported {result['episodes']} episodes")


def _pretrain(args) -> None:
    from toolkit.agents.bc import pretrain
    from toolkit.agents.configuration import NetworkConfig

    cfg = _bc_config(args)
    if args.init is not None:
        from toolkit.agents import checkpoint as ck

        ck.require_kind(args.init, ck.read_config(args.init), ck.ACTOR_RUNS, "pretrain --init")
        for flag in ("channels", "frame"):
            if getattr(args, flag) is not None:
                raise UsageError(f"pretrain --{flag}: --init keeps its run's network; drop one")
    widths = {} if args.channels is None else {"channels": args.channels}
    frame = args.frame or "world"
    net = NetworkConfig(use_gru=not args.no_gru, modes=args.modes, frame=frame, **widths)
    depth_aux = None
    if args.depth_aux is not None:
        from toolkit.agents.depth_aux import DepthAuxConfig

        depth_aux = DepthAuxConfig(str(args.depth_aux), weight=args.depth_weight)
    result = pretrain(args.dataset, args.out, cfg, net, init=args.init, depth_aux=depth_aux)
    how = "stopped early" if result["stopped_early"] else "done"
    print(
        f"{args.out}: {how} at step {result['step']}, "
        f"best validation MSE {result['best_val_loss']:.4f}"
    )


def _warmstart(args) -> None:
    from toolkit.agents.ddpg import DDPGConfig
    from toolkit.agents.warmstart import WarmstartConfig, warmstart

    cfg = WarmstartConfig(
        steps=args.steps, seed=args.seed, ddpg=DDPGConfig(mc_lower_bound=not args.no_mc_bound)
    )
    r = warmstart(args.dataset, args.init, args.out, cfg, critic_layernorm=args.critic_layernorm)
    print(
        f"{args.out}: mean Q {r['mean_q']:.3f} vs MC return {r['mean_mc_return']:.3f} on "
        f"{r['held_out_episodes']} held-out episodes ({100 * r['calibration_error']:.1f}% off)"
    )


def _online_config(args, with_demos: bool):
    from toolkit.agents.ddpg import DDPGConfig
    from toolkit.agents.online import OnlineConfig

    ddpg = from_flags(DDPGConfig, args, DDPG_DEMO_FLAGS if with_demos else DDPG_FLAGS)
    names = ONLINE_FLAGS + (ONLINE_DEMO_FLAGS if with_demos else ())
    return from_flags(OnlineConfig, args, names, ddpg=ddpg)


def _report_online(out, r) -> None:
    print(
        f"{out}: {r['env_steps']} env steps, {r['episodes']} episodes; held-out success "
        f"{100 * r['initial_eval_success']:.0f}% -> {100 * r['final_eval_success']:.0f}%"
    )


def _finetune(args) -> None:
    from toolkit.agents.online import finetune

    _report_online(
        args.out, finetune(args.init, args.dataset, args.out, _online_config(args, True))
    )


def _scratch(args) -> None:
    from toolkit.agents.configuration import NetworkConfig
    from toolkit.agents.online import scratch

    net = NetworkConfig(use_gru=not args.no_gru, critic_layernorm=args.critic_layernorm)
    _report_online(args.out, scratch(args.out, _online_config(args, False), net))


def _bc_config(args):
    from toolkit.agents.bc import BCConfig

    return from_flags(BCConfig, args, BC_FLAGS, seed=args.seed)


def _dagger(args) -> None:
    from toolkit.agents.dagger import DaggerConfig, dagger

    cfg = from_flags(
        DaggerConfig,
        args,
        DAGGER_FLAGS,
        bc=_bc_config(args),
        backend=args.backend,
        ray_address=args.ray_address,
    )
    r = dagger(args.init, args.dataset, args.out, cfg)
    last = r["last"]
    held = last.get("heldout_success")
    print(
        f"{args.out}: {r['iterations']} iterations; {last['aggregate_frames']} frames aggregated; "
        + (f"held-out success {100 * held:.0f}%" if held is not None else "no evaluation")
    )


def _ensemble(args) -> None:
    from toolkit.agents.ensemble import make_ensemble

    out = make_ensemble(args.runs, args.out)
    print(f"{out}: an ensemble of {len(args.runs)} runs (toolkit eval --policy {out})")


def _steer(args) -> None:
    from toolkit.agents.ensemble import make_steered

    out = make_steered(args.run, args.gain, args.out)
    print(f"{out}: {args.run} steering {args.gain:g}x (toolkit eval --policy {out})")


def _fence(args) -> None:
    from toolkit.agents.ensemble import make_fenced

    out = make_fenced(args.run, args.out, args.margin, args.rate)
    print(f"{out}: {args.run} inside the scene's bounds (toolkit eval --policy {out})")


def _eval(args) -> None:
    from toolkit.eval.runner import EvalConfig, evaluate

    cfg = from_flags(
        EvalConfig,
        args,
        EVAL_FLAGS,
        policy=args.policy,
        episodes=args.episodes,
        suite=args.suite,
        scenes=str(args.scenes) if args.scenes else None,
        backend=args.backend,
        ray_address=args.ray_address,
    )
    result = evaluate(cfg, args.out)
    for row, s in result["suites"].items():
        lo, hi = s["success_ci"]
        print(
            f"{row:18s} success {100 * s['success_rate']:5.1f}% [{100 * lo:.0f}, {100 * hi:.0f}]  "
            f"collision {100 * s['collision_rate']:5.1f}% "
            f"(out of bounds {100 * s['out_of_bounds_rate']:.0f}%)  "
            f"timeout {100 * s['timeout_rate']:5.1f}%  "
            f"SPL {s['spl']:.2f}"
        )
        if s.get("failures"):
            print(f"{'':18s} failed: " + ", ".join(f"{k} {n}" for k, n in s["failures"].items()))
    print(f"results in {args.out}/results.json")


def _report(args) -> None:
    from toolkit.eval.report import report

    print(f"wrote {report(args.dirs, args.out)}")


def _bench(args) -> None:
    from toolkit import bench

    rows = bench.run(only=args.only, quick=args.quick)
    print(bench.to_json(rows) if args.json else bench.format_table(rows))


def _demo(args) -> None:
    from toolkit.demo import DemoSizes, run_demo

    sizes = from_flags(DemoSizes, args, DEMO_FLAGS)
    summary = run_demo(args.out, seed=args.seed, camera=args.camera, sizes=sizes)
    expert = summary.pop("expert_dataset", None)
    pipeline = summary.pop("pipeline", None)
    shipped = summary.pop("shipped", None)
    for family, row in summary.items():
        print(
            f"scripted {family:9s} {row['outcome']:8s} "
            f"steps={row['steps']:3d} return={row['return']:.2f}"
        )
    if expert:
        print(
            f"expert dataset {expert['root']}: {expert['episodes']} episodes, "
            f"{expert['frames']} frames, "
            f"expert success {100 * expert['expert_success']:.1f}%"
        )
    if pipeline:
        print(
            f"warm-start calibration {100 * pipeline['calibration_error']:.1f}% off; "
            f"fine-tuned held-out success {100 * pipeline['finetune_eval_success']:.0f}%"
        )
        print(f"report: {pipeline['report']}")
    if shipped:
        for row, rate in shipped["success"]["shipped"].items():
            print(
                f"shipped policy {row:17s} {100 * rate:5.1f}%   "
                f"straight line {100 * shipped['success']['straight'][row]:5.1f}%"
            )
        print("side by side: " + ", ".join(shipped["figures"]))
    print(f"figures and GIFs in {args.out}/")


def main(argv: list[str] | None = None) -> int:
    # Entry points, not the library, choose the GL backend; it must precede `import mujoco`.
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    args = build_parser().parse_args(argv)
    from toolkit.agents.checkpoint import CheckpointError
    from toolkit.datasets.memory import DatasetError
    from toolkit.sim.scene import SceneError
    from toolkit.utils.errors import ConfigError

    handlers = {
        "scene": _scene,
        "collect": _collect,
        "dataset": _dataset,
        "pretrain": _pretrain,
        "warmstart": _warmstart,
        "finetune": _finetune,
        "scratch": _scratch,
        "dagger": _dagger,
        "ensemble": _ensemble,
        "steer": _steer,
        "fence": _fence,
        "eval": _eval,
        "report": _report,
        "bench": _bench,
        "demo": _demo,
    }
    try:
        if args.command in DIR_OUT:
            check_out_dir(args.out)
        handlers[args.command](args)
    except (
        UsageError,
        SceneError,
        DatasetError,
        CheckpointError,
        ConfigError,
        FileNotFoundError,
    ) as e:  # the user's input; any other exception is a bug and keeps its traceback
        if os.environ.get("TOOLKIT_DEBUG"):
            raise
        print(f"toolkit: error: {flag_message(str(e))}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
