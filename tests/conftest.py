import os

# Must precede the first `import mujoco` (the library never sets it itself).
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

# HF datasets binds its log handler to whatever sys.stderr is when it is first imported
# (here: the session's capture). Imported first inside a test, it would keep that test's
# capsys stream and log into a closed file ever after ("--- Logging error ---").
import datasets  # noqa: E402, F401
import pytest  # noqa: E402

from toolkit.sim.scene import Obstacle, Scene  # noqa: E402


def make_scene(
    obstacles=(),
    start=(-8.0, 0.0, 1.5),
    goal=(8.0, 0.0, 1.5),
    velocity=(0.0, 0.0, 0.0),
    goal_radius=1.0,
    name="test",
) -> Scene:
    return Scene(
        name=name,
        bounds_min=(-10.0, -5.0, 0.2),
        bounds_max=(10.0, 5.0, 5.0),
        start_position=start,
        start_velocity=velocity,
        goal_position=goal,
        goal_radius=goal_radius,
        obstacles=tuple(obstacles),
    )


@pytest.fixture
def empty_scene() -> Scene:
    return make_scene()


@pytest.fixture
def wall_scene() -> Scene:
    """A wall 3 m ahead of the start, spanning the whole arena: flying straight crashes."""
    return make_scene([Obstacle("box", (-5.0, 0.0, 2.5), (0.2, 6.0, 3.0))])


@pytest.fixture
def column_scene() -> Scene:
    return make_scene([Obstacle("cylinder", (-4.0, 0.0, 2.5), (0.5, 2.5))])


TINY = {"family": "spheres", "seed": 3, "block_size": 2}


@pytest.fixture
def cli_error(capsys):
    """Run the CLI on bad input: assert exit status 2 and one line on stderr; return it."""
    from toolkit.cli import main

    def run(argv: list[str]) -> str:
        with pytest.raises(SystemExit) as exc:
            raise SystemExit(main(argv))
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        return err

    return run


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """Four expert episodes, collected once for the whole session."""
    from toolkit.collect.collector import CollectConfig, collect

    out = tmp_path_factory.mktemp("data") / "tiny"
    collect(CollectConfig(episodes=4, **TINY), out, progress=False)
    return out
