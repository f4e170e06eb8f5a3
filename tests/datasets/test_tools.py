import json
import shutil

import h5py
import numpy as np
import pytest

from toolkit.cli import main
from toolkit.datasets import hdf5, tools
from toolkit.datasets.memory import DatasetError, FrameStore
from toolkit.datasets.writer import open_lerobot

ARRAYS = ("frames", "states", "actions", "rewards", "dones", "successes", "starts", "ends")


def test_info(tiny_dataset, capsys):
    result = tools.info(tiny_dataset)
    assert result["episodes"] == 4 and result["families"] == {"spheres": 4}
    assert result["expert_success"] == 1.0
    assert len(result["stats"]["observation.state"]["min"]) == 9
    assert main(["dataset", "info", str(tiny_dataset)]) == 0
    out = capsys.readouterr().out
    assert "4 episodes" in out and "spheres (4)" in out
    assert "frames: gray, 90 degrees across, yaw held" in out


def test_robomimic_round_trip_is_exact(tiny_dataset, tmp_path):
    h5 = tmp_path / "demo.h5"
    hdf5.export_robomimic(tiny_dataset, h5)
    with h5py.File(h5) as f:
        g = f["data/demo_0"]
        assert g["obs/image"].dtype == np.uint8 and g["obs/image"].shape[1:] == (72, 128)
        assert g["obs/state"].shape[1] == 9 and g["actions"].shape[1] == 3
        np.testing.assert_array_equal(g["next_obs/image"][:-1], g["obs/image"][1:])
        assert g.attrs["num_samples"] == len(g["actions"])
        assert f["data"].attrs["total"] == sum(len(f["data"][k]["actions"]) for k in f["data"])
        assert json.loads(g.attrs["scene"])["format"] == "toolkit-scene/1"
    back = tmp_path / "back"
    hdf5.import_robomimic(h5, back)
    a, b = FrameStore.load(tiny_dataset), FrameStore.load(back)
    for k in ARRAYS:
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
    assert a.scenes == b.scenes
    tools.validate(back)


def test_merge_keeps_scenes(tiny_dataset, tmp_path):
    out = tmp_path / "merged"
    assert main(["dataset", "merge", str(out), str(tiny_dataset), str(tiny_dataset)]) == 0
    a, m = FrameStore.load(tiny_dataset), FrameStore.load(out)
    assert m.num_episodes == 8 and m.scenes == a.scenes + a.scenes
    np.testing.assert_array_equal(m.frames[: len(a)], a.frames)
    assert tools.scene_of(out, 5).name == tools.scene_of(tiny_dataset, 1).name
    # Each source's data file is kept, not reread into one growing shard, and lerobot
    # reads the merge across them.
    files = sorted((out / "data").glob("chunk-*/file-*.parquet"))
    assert len(files) == 2 * len(list((tiny_dataset / "data").glob("chunk-*/file-*.parquet")))
    ds = open_lerobot(out)
    last = ds[len(ds) - 1]
    assert int(last["episode_index"]) == 7 and int(last["index"]) == len(m) - 1
    np.testing.assert_array_equal(last["action"].numpy(), m.actions[-1])


def test_minari_export_loads(tiny_dataset, tmp_path, monkeypatch):
    import minari

    hdf5.export_minari(tiny_dataset, tmp_path / "minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    ds = minari.load_dataset("uav-toolkit/expert-v0")
    store = FrameStore.load(tiny_dataset)
    assert ds.total_episodes == 4 and ds.total_steps == len(store)
    ep = next(ds.iterate_episodes())
    n = int(store.ends[0])
    np.testing.assert_array_equal(ep.observations["image"][:n], store.frames[:n])
    np.testing.assert_array_equal(ep.actions, store.actions[:n])
    assert ep.terminations[-1]


def test_validate_catches_corruption(tiny_dataset, tmp_path, capsys):
    broken = tmp_path / "broken"
    shutil.copytree(tiny_dataset, broken)
    info = json.loads((broken / "meta/info.json").read_text())
    info["features"].pop("next.success")
    (broken / "meta/info.json").write_text(json.dumps(info))
    with pytest.raises(DatasetError, match="feature 'next.success' missing"):
        tools.validate(broken)
    (broken / "meta/info.json").write_text("{")
    with pytest.raises(DatasetError, match="corrupt JSON"):
        tools.validate(broken)
    shutil.rmtree(broken)
    shutil.copytree(tiny_dataset, broken)
    for f in (broken / "data").rglob("*.parquet"):
        f.write_bytes(f.read_bytes()[:1000])
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["dataset", "validate", str(broken)]))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "broken" in err and len(err.strip().splitlines()) == 1


def test_import_rejects_bad_files(tmp_path):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"nope")
    with pytest.raises(DatasetError, match="not a readable HDF5"):
        hdf5.import_robomimic(bad, tmp_path / "o")
    with h5py.File(tmp_path / "empty.h5", "w") as f:
        f.create_group("other")
    with pytest.raises(DatasetError, match="no 'data' group"):
        hdf5.import_robomimic(tmp_path / "empty.h5", tmp_path / "o")
