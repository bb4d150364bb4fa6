"""agv-model: training lowers the loss, exports agree, evaluation and bad inputs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Dict, Optional

import numpy as np
import pandas as pd
import pytest
import torch

from dataset import tables
from dataset.runconfig import legacy_config
from model import checkpoint
from model.cli import main
from model.config import TrainConfig
from model.errors import ModelError
from model.features import FEATURES, design
from model.noise_floor import NoiseFloorConfig, noise_floor
from model.predictor import Predictor
from model.split import split_trials
from model.train import predict, train
from nodes.common.config import config_hash
from nodes.sim.settings import AgvConfig, config_from_mapping

DIGEST, CONFIG = legacy_config()
TINY = TrainConfig.of(hidden=(16, 16), max_epochs=30, batch_size=32, learning_rate=1e-2)


def synthetic_trials(
    n: int, seed: int = 0, driver: str = "legacy-robot", prefix: str = "syn"
) -> pd.DataFrame:
    """Trials whose docking distance is a smooth function of the features plus noise."""
    rng = np.random.default_rng(seed)
    wall = np.where(np.arange(n) % 2 == 0, "straight", "L")
    d0 = rng.uniform(250, 850, n)
    angle = rng.uniform(-0.3, 0.3, n)
    setpoint = rng.uniform(300, 700, n)
    speed = rng.uniform(2.5, 2.8, n)
    front = np.where(wall == "L", rng.uniform(150, 400, n), np.nan)
    ahead = np.where(wall == "L", rng.uniform(3000, 6000, n), np.nan)  # the end wall
    # what the forward sensors read at the start: L the end wall; straight, as in the
    # simulator, often a far hit of the side wall (their beams are not parallel to it), or none
    far_side_wall = np.where(rng.random(n) < 0.5, rng.uniform(2000, 11000, n), np.nan)
    initial_front = np.where(wall == "L", ahead - 120.0, far_side_wall)
    distance = 800 + 2.0 * np.abs(d0 - setpoint) - 900 * angle + 100 * speed
    l_distance = np.nan_to_num(ahead) - 400 - np.nan_to_num(front)
    distance = np.where(wall == "L", l_distance, distance) + rng.normal(0, 5, n)
    rows = []
    for i in range(n):
        rows.append(
            {
                "trial": f"{prefix}/{wall[i]}_{i:05d}",
                "trial_id": i,
                "source": f"syn/{i}.bag",
                "sha256": "0" * 64,
                "driver": driver,
                "wall_type": wall[i],
                "sensor": "pololu",
                "controller": "default",
                "config_hash": DIGEST,
                "noise_seed": str(i),
                "base_speed": speed[i],
                "distance_from_wall": d0[i],
                "rotation_angle": angle[i],
                "distance_setpoint": setpoint[i],
                "front_setpoint": front[i],
                "initial_front_distance": initial_front[i],
                "end_wall_ahead": ahead[i],
                "outcome": "docked",
                "docking_time": distance[i] / 134.0,
                "docking_distance": distance[i],
                "distance_source": "ground_truth",
                "distance_error_mm": rng.normal(0, 1),
                "angle_error_rad": rng.normal(0, 0.003),
                "front_error_mm": rng.normal(0, 1) if wall[i] == "L" else np.nan,
                "steps": 3,
            }
        )
    return tables.trials_frame(rows)


def write_synthetic(
    folder: Path, trials: pd.DataFrame, config: Optional[Dict[str, Any]] = None
) -> Path:
    """A dataset folder of ``trials`` whose manifest records ``config`` (default: defaults)."""
    from dataset.bagread import TrialData
    from dataset.records import TrialRow

    data = []
    for _, row in trials.iterrows():
        t = np.array([0.0, 0.5, 1.0])
        steps = {
            "time_s": t,
            "distance_mm": row["distance_from_wall"] + 10 * t,
            "angle_rad": row["rotation_angle"] * (1 - t),
            "angle_setpoint_rad": 0 * t,
        }
        data.append(TrialData(TrialRow(**row.to_dict()), steps))
    manifest = {
        "schema_version": tables.SCHEMA_VERSION,
        "trials": len(trials),
        "configs": {DIGEST: config or CONFIG},
    }
    tables.write_dataset(folder, trials, tables.steps_frame(data), manifest)
    return folder


@pytest.fixture(scope="module")
def trained_dir(tmp_path_factory: pytest.TempPathFactory) -> Dict[str, Path]:
    root = tmp_path_factory.mktemp("model")
    data = write_synthetic(root / "data", synthetic_trials(300))
    out = root / "model"
    argv = ["train", str(data), "-o", str(out), "--epochs", "40", "--hidden", "32", "32"]
    argv += ["--learning-rate", "1e-2", "--quiet"]  # a short cycle needs a higher peak
    assert main(argv) == 0
    return {"data": data, "model": out}


def test_a_tiny_training_run_lowers_the_loss() -> None:
    trained = train(synthetic_trials(200), TINY)
    for name, history in trained.history.items():
        assert history[-1]["train_loss"] < 0.5 * history[0]["train_loss"], name
        assert min(h["val_mae_mm"] for h in history) < history[0]["val_mae_mm"]


def test_training_is_deterministic_for_a_seed() -> None:
    one, two = train(synthetic_trials(120), TINY), train(synthetic_trials(120), TINY)
    for a, b in zip(one.net.state_dict().values(), two.net.state_dict().values()):
        assert torch.equal(a, b)
    reseeded = dataclasses.replace(TINY, trainer=dataclasses.replace(TINY.trainer, seed=1))
    other = train(synthetic_trials(120), reseeded)
    assert other.split != one.split


def test_split_is_by_trial_and_stratified() -> None:
    keys = [f"k{i}" for i in range(100)]
    walls = ["L" if i % 4 == 0 else "straight" for i in range(100)]
    split = split_trials(keys, walls, (0.7, 0.15, 0.15), seed=3)
    sets = [set(v) for v in split.values()]
    assert set().union(*sets) == set(keys) and sum(len(s) for s in sets) == 100
    assert sum(1 for k in split["test"] if walls[keys.index(k)] == "L") in (3, 4)
    with pytest.raises(ModelError, match="not unique"):
        split_trials(["a", "a", "b"], ["L"] * 3, (0.7, 0.15, 0.15), 0)


@pytest.mark.filterwarnings("ignore:`torch.jit.load` is deprecated:DeprecationWarning")
def test_reloaded_checkpoint_and_torchscript_predict_like_the_trained_model(
    trained_dir: Dict[str, Path],
) -> None:
    frame = synthetic_trials(40, seed=9)
    net, meta = checkpoint.load(trained_dir["model"])
    x, wall = design(frame, meta["features"], meta["walls"])
    ours = predict(net, x, wall)
    scripted = torch.jit.load(str(trained_dir["model"] / checkpoint.TORCHSCRIPT))
    with torch.no_grad():
        exported = scripted(torch.from_numpy(x), torch.from_numpy(wall)).numpy()
    np.testing.assert_allclose(exported, ours, rtol=1e-6)
    assert not scripted(torch.from_numpy(x), torch.from_numpy(wall)).requires_grad  # frozen
    assert (ours[:, 0] <= ours[:, 1]).all() and (ours[:, 1] <= ours[:, 2]).all()
    row = frame.iloc[1]
    values = {f: row[f] for f in FEATURES}
    low, median, high = Predictor(str(trained_dir["model"] / "model.ts")).predict(
        row["wall_type"], values
    )
    assert median == pytest.approx(float(ours[1, 1]), rel=1e-6)
    config = json.loads((trained_dir["model"] / checkpoint.CONFIG).read_text())
    assert config["features"] == list(FEATURES) and set(config["split"]) == {"train", "val", "test"}
    assert config["provenance"]["dataset"] == str(trained_dir["data"])


def test_predict_cli_prints_the_interval(
    trained_dir: Dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = [
        "predict",
        str(trained_dir["model"]),
        "--distance-from-wall",
        "400",
        "--rotation-angle",
        "0.1",
        "--distance-setpoint",
        "500",
        "--base-speed",
        "2.6",
    ]
    assert main(args) == 0
    assert "docking distance" in capsys.readouterr().out
    assert main([*args, "--wall", "L", "--front-setpoint", "200", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["low_mm"] <= out["docking_distance_mm"] <= out["high_mm"] and out["wall"] == "L"
    # the corner's reading moves the L prediction (the network uses it)
    near, far = [], []
    for reading, into in (("3200", near), ("5800", far)):
        argv = [*args, "--wall", "L", "--front-setpoint", "200", "--json"]
        assert main([*argv, "--initial-front-distance", reading]) == 0
        into.append(json.loads(capsys.readouterr().out)["docking_distance_mm"])
    assert far[0] - near[0] > 1000.0, (near, far)
    assert main([*args, "--initial-front-distance", "-3"]) == 2
    assert "--initial-front-distance: must be a finite number in (0, 20000]" in (
        capsys.readouterr().err
    )


def test_crossing_quantile_heads_still_give_an_ordered_interval(
    trained_dir: Dict[str, Path],
) -> None:
    import torch

    from model.predictor import Predictor

    predictor = Predictor(str(trained_dir["model"] / "model.ts"))

    class Crossing(torch.nn.Module):
        def forward(self, x: Any, wall: Any) -> Any:
            return torch.tensor([[900.0, 400.0, 600.0]])

    predictor.module = Crossing()
    values = {"distance_from_wall": 400.0, "rotation_angle": 0.1, "distance_setpoint": 500.0}
    assert predictor.predict("straight", {**values, "base_speed": 2.6}) == (400.0, 600.0, 900.0)


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--distance-from-wall", "nan"),
        ("--distance-from-wall", "-5"),
        ("--rotation-angle", "inf"),
        ("--distance-setpoint", "100"),
        ("--base-speed", "0"),
        ("--base-speed", "50"),
    ],
)
def test_predict_refuses_inputs_outside_their_range(
    trained_dir: Dict[str, Path], capsys: pytest.CaptureFixture[str], flag: str, value: str
) -> None:
    good = {
        "--distance-from-wall": "400",
        "--rotation-angle": "0.1",
        "--distance-setpoint": "500",
        "--base-speed": "2.6",
    }
    argv = ["predict", str(trained_dir["model"]), "--json"]
    for name, v in {**good, flag: value}.items():
        argv += [name, v]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert f"{flag}: must be a finite number in" in json.loads(captured.out)["error"]
    assert captured.err.count("\n") == 1 and "NaN" not in captured.out


def test_evaluate_writes_metrics_figures_and_report(
    trained_dir: Dict[str, Path], tmp_path: Path
) -> None:
    other = write_synthetic(tmp_path / "other", synthetic_trials(60, seed=5, prefix="other"))
    out = tmp_path / "report"
    assert main(["evaluate", str(trained_dir["model"]), str(other), "-o", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["trials_evaluated"] == 60 and metrics["noise_floor"] is None
    for wall in ("straight", "L"):
        assert set(metrics["baselines"]) == {"mean", "linear", "gradient_boosting"}
        net = metrics["network"]["by_wall_type"][wall]
        assert net["mae_mm"] < metrics["baselines"]["mean"]["by_wall_type"][wall]["mae_mm"]
        assert 0 <= net["interval_coverage"] <= 1
    assert metrics["network"]["by_base_speed"]
    report = (out / "report.md").read_text()
    for name in metrics["figures"].values():
        assert (out / name).stat().st_size > 1000 and f"({name})" in report
    own = tmp_path / "own"
    assert (
        main(["evaluate", str(trained_dir["model"]), str(trained_dir["data"]), "-o", str(own)]) == 0
    )
    own_metrics = json.loads((own / "metrics.json").read_text())
    assert own_metrics["evaluated"] == "test split"
    assert own_metrics["trials_evaluated"] == len(
        checkpoint.load(trained_dir["model"])[1]["split"]["test"]
    )


def test_evaluation_uses_the_config_the_trials_ran_with(
    trained_dir: Dict[str, Path], tmp_path: Path
) -> None:
    custom = dict(CONFIG, controllers={**CONFIG["controllers"]})
    default = CONFIG["controllers"]["default"]
    stop = dict(default["stop"], distance_tolerance_mm=7.5, angle_tolerance_rad=0.0125)
    custom["controllers"]["default"] = dict(default, stop=stop)
    for name, config, text in (
        ("custom", custom, "distance ±7.5 mm, angle ±0.0125 rad"),
        ("default", CONFIG, "distance ±2 mm, angle ±0.012 rad"),
    ):
        trials = synthetic_trials(40, seed=9, driver="agv-sim", prefix=name)
        data = write_synthetic(tmp_path / name, trials, config)
        out = tmp_path / f"report-{name}"
        small_floor = ["--conditions", "2", "--repeats", "2"]
        assert (
            main(["evaluate", str(trained_dir["model"]), str(data), "-o", str(out), *small_floor])
            == 0
        )
        metrics = json.loads((out / "metrics.json").read_text())
        assert text in (out / "report.md").read_text()
        assert metrics["noise_floor"]["config_hash"] == config_hash(config_from_mapping(config))


def test_a_dataset_without_its_config_is_refused(
    trained_dir: Dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = write_synthetic(tmp_path / "old", synthetic_trials(20, seed=3, prefix="o"))
    manifest = data / tables.MANIFEST_FILE
    manifest.write_text(json.dumps({"schema_version": 1, "trials": 20}))
    assert main(["evaluate", str(trained_dir["model"]), str(data), "-o", str(tmp_path / "r")]) == 2
    assert "dataset.json records no config" in capsys.readouterr().err


def _text_speed(frame: pd.DataFrame) -> pd.DataFrame:
    frame = frame.assign(base_speed=frame["base_speed"].astype(str))
    frame.loc[3, "base_speed"] = "fast"
    return frame


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda f: f.drop(columns=["base_speed"]), "missing columns base_speed (renamed"),
        (
            lambda f: f.rename(columns={"docking_distance": "distance"}),
            "missing columns docking_distance",
        ),
        (_text_speed, "column base_speed: 1 of its values are not numbers (e.g. 'fast' in"),
        (lambda f: f.assign(wall_type="U"), "unknown wall types U (known: straight, L)"),
    ],
)
def test_train_names_a_bad_column_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: Any, message: str
) -> None:
    data = tmp_path / "data"
    frame = change(synthetic_trials(30))
    tables.write_dataset(data, frame, pd.DataFrame({"trial": []}), {"configs": {DIGEST: CONFIG}})
    assert main(["train", str(data), "-o", str(tmp_path / "m"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (tmp_path / "m").exists()


def test_evaluate_keeps_an_existing_report_and_leaves_nothing_on_error(
    trained_dir: Dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = write_synthetic(tmp_path / "other", synthetic_trials(30, seed=6, prefix="o"))
    out = tmp_path / "report"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    argv = ["evaluate", str(trained_dir["model"]), str(other), "-o", str(out)]
    assert main(argv) == 2
    assert "already exists (use --force" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep"
    assert main([*argv, "--force"]) == 0 and (out / "report.md").is_file()
    assert not (out / "mine.txt").exists()
    bad = tmp_path / "bad"
    frame = synthetic_trials(20).drop(columns=["base_speed"])
    tables.write_dataset(bad, frame, pd.DataFrame({"trial": []}), {"configs": {DIGEST: CONFIG}})
    failed = tmp_path / "failed"
    assert main(["evaluate", str(trained_dir["model"]), str(bad), "-o", str(failed)]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad", "other", "report"]


def test_bad_inputs_give_one_error_line(
    trained_dir: Dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(
            [
                "evaluate",
                str(tmp_path / "none"),
                str(trained_dir["data"]),
                "-o",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    assert "none: no model checkpoint (model.pt) there" in capsys.readouterr().err
    wrong = synthetic_trials(20).drop(columns=["base_speed"]).assign(battery_v=12.0)
    write_synthetic_frame = tmp_path / "wrong"
    manifest = {"configs": {DIGEST: CONFIG}}
    tables.write_dataset(write_synthetic_frame, wrong, pd.DataFrame({"trial": []}), manifest)
    assert (
        main(
            [
                "evaluate",
                str(trained_dir["model"]),
                str(write_synthetic_frame),
                "-o",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing base_speed; extra battery_v" in err[0]
    empty = tmp_path / "empty"
    tables.write_dataset(
        empty, synthetic_trials(4).iloc[0:0], pd.DataFrame({"trial": []}), manifest
    )
    assert main(["train", str(empty), "-o", str(tmp_path / "m")]) == 2
    assert "the dataset has no trials" in capsys.readouterr().err
    assert main(["train", str(tmp_path / "nowhere"), "-o", str(tmp_path / "m")]) == 2
    assert "not a dataset folder" in capsys.readouterr().err
    assert (
        main(
            [
                "predict",
                str(tmp_path),
                "--distance-from-wall",
                "1",
                "--rotation-angle",
                "0",
                "--distance-setpoint",
                "1",
                "--base-speed",
                "1",
            ]
        )
        == 2
    )
    assert "no TorchScript model (model.ts) there" in capsys.readouterr().err
    assert main(["train", str(trained_dir["data"]), "-o", str(trained_dir["model"])]) == 2
    assert "already exists (use --force" in capsys.readouterr().err


def test_noise_floor_is_zero_without_noise_and_positive_with_it() -> None:
    config = AgvConfig()
    quiet = dataclasses.replace(config, sim=config.sim.without_noise())
    silent: Any = noise_floor(["L"], NoiseFloorConfig(3, 2), config=quiet)
    assert silent["L"]["floor_mm"] == pytest.approx(0.0, abs=1e-9)
    noisy: Any = noise_floor(["L"], NoiseFloorConfig(3, 2), config=config)
    assert noisy["L"]["floor_mm"] > 0 and noisy["L"]["docked_share"] == 1.0
    with pytest.raises(ModelError, match=">= 2 conditions"):
        NoiseFloorConfig(1, 2)


def test_a_zero_noise_floor_gives_no_ratio() -> None:
    """Noise switched off (sim.noise false in the data's config): the floor is 0, and the
    report says n/a instead of dividing by it."""
    from model.evaluate import compare

    result = {
        "network": {"by_wall_type": {"L": {"mae_mm": 1.5, "interval_coverage": 0.9}}},
        "baselines": {"mean": {"by_wall_type": {"L": {"mae_mm": 3.0}}}},
        "noise_floor": {"L": {"floor_mm": 0.0}},
    }
    row = compare(result)["L"]
    assert row["noise_floor_mm"] == 0.0 and row["mae_over_noise_floor"] is None
    result["noise_floor"] = {"L": {"floor_mm": 0.5}}
    assert compare(result)["L"]["mae_over_noise_floor"] == 3.0


def test_noise_floor_of_several_presets_side_by_side(
    trained_dir: Dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--controller default legacy: one file with both presets' floors on the same
    conditions, a side-by-side table; evaluate takes the data's preset from it and refuses a
    floor of another preset."""
    both = tmp_path / "both.json"
    small = ["--conditions", "3", "--repeats", "2"]
    argv = ["noise-floor", "-o", str(both), *small, "--controller", "default", "legacy"]
    assert main(argv) == 0
    table = capsys.readouterr().out
    assert "default [mm]" in table and "legacy [mm]" in table and "default / legacy" in table
    floors = json.loads(both.read_text())
    assert set(floors["presets"]) == {"default", "legacy"}
    for wall in ("straight", "L"):
        assert floors["presets"]["legacy"][wall]["floor_mm"] >= 0.0
    data = write_synthetic(tmp_path / "d", synthetic_trials(40, seed=9, driver="agv-sim"))
    out = tmp_path / "report"
    argv = ["evaluate", str(trained_dir["model"]), str(data), "-o", str(out)]
    assert main([*argv, "--noise-floor", str(both)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["noise_floor"]["controller"] == "default"
    legacy = tmp_path / "legacy.json"
    assert main(["noise-floor", "-o", str(legacy), *small, "--controller", "legacy"]) == 0
    assert main([*argv, "--force", "--noise-floor", str(legacy)]) == 2
    assert "computed for preset 'legacy', but the trials ran with 'default'" in (
        capsys.readouterr().err
    )
