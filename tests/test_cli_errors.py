"""Every subcommand's ordinary bad input: exit status 2 and one line on stderr (the
`cli_error` fixture asserts both). Bugs keep their traceback."""

import os
import shutil

import pytest

from toolkit.cli import main


@pytest.fixture(scope="module")
def runs(tiny_dataset, tmp_path_factory):
    """A 2-step pretrain run and a dataset directory with a corrupt parquet file."""
    root = tmp_path_factory.mktemp("runs")
    assert main(["pretrain", "--dataset", str(tiny_dataset), "--out", str(root / "bc"),
                 "--steps", "2", "--batch-size", "8"]) == 0  # fmt: skip
    corrupt = root / "corrupt"  # a real dataset whose data file is garbage
    shutil.copytree(tiny_dataset, corrupt)
    for f in (corrupt / "data").rglob("*.parquet"):
        f.write_bytes(b"garbage")
    (root / "a-file").write_text("x")
    return root


DIR_OUT = {
    "collect": ["collect", "--episodes", "1"],
    "pretrain": ["pretrain", "--dataset", "{data}"],
    "warmstart": ["warmstart", "--dataset", "{data}", "--init", "{bc}"],
    "finetune": ["finetune", "--dataset", "{data}", "--init", "{bc}"],
    "scratch": ["scratch"],
    "dagger": ["dagger", "--dataset", "{data}", "--init", "{bc}"],
    "eval": ["eval", "--policy", "straight", "--suite", "train", "--episodes", "1"],
    "report": ["report", "{bc}"],
    "demo": ["demo"],
}


def _argv(name: str, runs, tiny_dataset) -> list[str]:
    return [a.format(data=tiny_dataset, bc=runs / "bc") for a in DIR_OUT[name]]


@pytest.mark.parametrize("name", sorted(DIR_OUT))
def test_out_that_is_a_file_or_below_one(name, runs, tiny_dataset, cli_error):
    argv = _argv(name, runs, tiny_dataset)
    assert "exists and is not a directory" in cli_error([*argv, "--out", str(runs / "a-file")])
    below = str(runs / "a-file" / "sub")
    assert "cannot create it" in cli_error([*argv, "--out", below])


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_out(runs, tiny_dataset, cli_error, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        err = cli_error([*_argv("pretrain", runs, tiny_dataset), "--out", str(locked)])
        assert "not writable" in err
    finally:
        locked.chmod(0o700)


@pytest.mark.parametrize("stage", ["pretrain", "warmstart", "finetune", "dagger"])
def test_missing_and_corrupt_datasets(stage, runs, tiny_dataset, cli_error, tmp_path):
    argv = _argv(stage, runs, tiny_dataset)
    at = argv.index("--dataset") + 1
    argv[at] = str(tmp_path / "missing")
    assert "not a LeRobot v3 dataset" in cli_error([*argv, "--out", str(tmp_path / "o1")])
    argv[at] = str(runs / "corrupt")
    err = cli_error([*argv, "--out", str(tmp_path / "o2")])
    assert str(runs / "corrupt") in err and ("parquet" in err.lower() or "cannot load" in err)


@pytest.mark.parametrize("stage", ["warmstart", "finetune", "dagger"])
def test_init_of_the_wrong_kind(stage, runs, tiny_dataset, cli_error, tmp_path):
    argv = _argv(stage, runs, tiny_dataset)
    at = argv.index("--init") + 1
    argv[at] = str(tiny_dataset)  # a dataset, not a run
    assert "not a toolkit run" in cli_error([*argv, "--out", str(tmp_path / "o1")])
    if stage != "finetune":  # finetune may start from a warm-start run; these may not
        ws = tmp_path / "ws"
        ws.mkdir()
        (ws / "config.json").write_text('{"kind": "warmstart", "network": {}}')
        argv[at] = str(ws)
        err = cli_error([*argv, "--out", str(tmp_path / "o2")])
        assert f"{stage} starts from a 'bc' run or a 'dagger' run, this is a 'warmstart' run" in err


def test_policy_and_report_inputs(runs, tiny_dataset, cli_error, tmp_path):
    err = cli_error(["eval", "--policy", str(tiny_dataset), "--suite", "train", "--episodes", "1",
                     "--out", str(tmp_path / "e")])  # fmt: skip
    assert "not a toolkit run" in err
    err = cli_error(["report", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")])
    assert "nothing" in err
    err = cli_error(["dataset", "merge", str(runs / "bc"), str(tiny_dataset)])
    assert "exists and is not empty" in err
    for sub in ("info", "validate"):
        assert "not a LeRobot v3 dataset" in cli_error(["dataset", sub, str(tmp_path / "none")])
    err = cli_error(["dataset", "export", str(tmp_path / "none"), str(tmp_path / "x.h5"),
                     "--format", "robomimic"])  # fmt: skip
    assert "not a LeRobot v3 dataset" in err


def test_library_errors_name_fields_and_the_cli_names_flags(cli_error, tmp_path):
    from toolkit.collect.collector import CollectConfig
    from toolkit.utils.errors import ConfigError

    with pytest.raises(ConfigError, match=r"CollectConfig\.action_noise must be in \[0, 1\]"):
        CollectConfig(episodes=1, action_noise=2.0)
    err = cli_error(["collect", "--episodes", "1", "--action-noise", "2", "--out", str(tmp_path)])
    assert err == "toolkit: error: --action-noise must be in [0, 1], got 2.0"


def test_internal_errors_keep_their_traceback(monkeypatch, tmp_path):
    import toolkit.cli as cli

    def bug(args):
        raise ValueError("an internal bug, not the user's input")

    monkeypatch.setattr(cli, "_eval", bug)
    with pytest.raises(ValueError, match="internal bug"):
        main(["eval", "--policy", "straight", "--suite", "train", "--episodes", "1",
              "--out", str(tmp_path / "e")])  # fmt: skip


def test_negative_seeds_are_refused_by_the_configs(cli_error, tmp_path):
    for argv in (["pretrain", "--dataset", "d"], ["warmstart", "--dataset", "d", "--init", "i"],
                 ["scratch"]):  # fmt: skip
        err = cli_error([*argv, "--seed", "-2", "--out", str(tmp_path / argv[0])])
        assert err == "toolkit: error: --seed must be a non-negative integer, got -2"
