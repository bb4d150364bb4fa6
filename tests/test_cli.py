import json
from pathlib import Path

import pytest

from nodes.sim.settings import AgvConfig, config_as_yaml_mapping, load_config
from nodes.simrun.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_json_summary_has_every_promised_field(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--wall", "both", "--trials", "3", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "trials",
        "docked",
        "success_rate",
        "collisions",
        "distance_error_mm",
        "angle_error_rad",
        "front_error_mm",
        "docking_time_s",
        "docking_distance_mm",
        "wall_seconds",
        "trials_per_second",
    ):
        assert key in out, key
    assert out["trials"] == 6
    assert set(out["distance_error_mm"]) == {"p50", "p95", "max"}
    assert set(out["docking_time_s"]) == {"p50", "p95"}


def test_table_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--wall", "straight", "--trials", "2", "--controller", "legacy"]) == 0
    out = capsys.readouterr().out
    assert "docked" in out and "|distance error|" in out


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "culprit"),
    [(["run", "--trials", "-5"], "--trials"), (["run", "--wall", "U"], "--wall")],
)
def test_bad_argument_names_itself(
    argv: list, culprit: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code != 0
    assert culprit in _error_line(capsys)


def _run_with_config(path: Path, capsys: pytest.CaptureFixture[str]) -> str:
    assert main(["run", "--trials", "1", "--config", str(path)]) == 2
    return _error_line(capsys)


@pytest.mark.parametrize(
    ("text", "culprit"),
    [
        ("sim:\n  pololu:\n    noise_sigma_mm: -1\n", "sim.pololu.noise_sigma_mm"),
        (
            "controllers:\n  default:\n    distance_pid:\n      kq: 1\n",
            "default_controller.distance_pid.kq: unknown field",
        ),
    ],
)
def test_bad_config_names_file_and_field(
    text: str, culprit: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    line = _run_with_config(bad, capsys)
    assert culprit in line and str(bad) in line


def test_missing_config_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert "none.yaml" in _run_with_config(tmp_path / "none.yaml", capsys)


def test_a_config_builds_on_its_base(tmp_path: Path) -> None:
    """``base:`` names a config file (relative to this one) whose overrides come first; this
    file's win, in the simulator's and the nodes' loaders alike."""
    from nodes.control.settings import load_control_config

    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "robot.yaml").write_text(
        "sim:\n  robot:\n    left_motor:\n      gain_rad_s_per_pwm: 0.3\n"
        "      dead_zone_pwm: 400\nwheels:\n  left:\n    dead_zone_offset_pwm: 400\n"
    )
    run = tmp_path / "run.yaml"
    run.write_text(
        "base: robots/robot.yaml\nsim:\n  robot:\n    left_motor:\n      dead_zone_pwm: 350\n"
    )
    motor = load_config(run).sim.robot.left_motor
    assert (motor.gain_rad_s_per_pwm, motor.dead_zone_pwm) == (0.3, 350)
    assert load_control_config(run).wheels.left.dead_zone_offset_pwm == 400
    # the shipped legacy-script profile is the calibrated robot as a rides_500_2 replay runs it
    from pipeline.rides import campaigns, load_rides, replay_config

    shipped = load_config(ROOT / "config" / "robots" / "vc200-legacy-script.yaml")
    profile = load_config(ROOT / "config" / "robots" / "vc200.yaml")
    steps = shipped.sim.loop_step_quantiles_s
    rides = ROOT.parent / "shared" / "data" / "legacy-robot" / "rides_500_2"
    if rides.is_dir():  # (its step lengths are that campaign's)
        (campaign,) = campaigns(load_rides([rides])[0], 1)
        assert steps == campaign.loop_steps_s
    replay = replay_config(profile, "legacy", 2.28, 65.0, 0.001, 0.0, steps)
    assert shipped.sim == replay.sim and not shipped.legacy_controller.monitor.enabled
    assert shipped.legacy_controller == replay.legacy_controller
    assert shipped.legacy_wheels == replay.legacy_wheels


@pytest.mark.parametrize(
    ("text", "culprit"),
    [("base: me.yaml\n", "cycle"), ("base: gone.yaml\n", "gone.yaml"), ("base: 3\n", "base")],
)
def test_a_bad_base_names_the_file(
    text: str, culprit: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    me = tmp_path / "me.yaml"
    me.write_text(text)
    line = _run_with_config(me, capsys)
    assert culprit in line and "me.yaml" in line


def test_shipped_yaml_equals_the_defaults() -> None:
    import yaml

    shipped = yaml.safe_load((ROOT / "config" / "agv.yaml").read_text())
    assert shipped == config_as_yaml_mapping(AgvConfig())
    assert load_config(ROOT / "config" / "agv.yaml") == AgvConfig()


@pytest.mark.parametrize("bad", ["..", ".", "a/b", "../x", "", "/abs", "x" * 65, "-x"])
def test_a_run_name_must_be_a_plain_name(
    bad: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """agv-main --run names folders it replaces: '..' once deleted the whole --root."""
    from pipeline.main_job import JobConfig
    from pipeline.main_job import main as agv_main

    keep = tmp_path / "keep.txt"
    keep.write_text("mine")
    with pytest.raises(SystemExit) as stop:
        agv_main(["--root", str(tmp_path), f"--run={bad}"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--run: must be a plain name" in err[0]
    assert keep.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]
    with pytest.raises(ValueError, match="run: must be a plain name"):
        JobConfig(run=bad, root=tmp_path)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--trials", "0"], "argument --trials: must be >= 1, got 0"),
        (["--trials", "x"], "argument --trials: must be an integer"),
        (["--seed", "99999999999999999999999"], "argument --seed: must be below 2^63"),
        (["--seed", "-5"], "argument --seed: must be >= 0, got -5"),
    ],
)
def test_bad_numbers_are_one_line_naming_the_flag(
    argv: list, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["run", *argv, "--quiet"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
