"""Every CLI writes its output whole or not at all: out of disk, interrupted or killed, it
leaves the output as it was and says so in one line; an existing output needs --force."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List

import pytest

from dataset.cli import main as dataset_main
from model.cli import main as model_main
from nodes.common.outputs import partial_name, remove_stale_partials, staged_file, staged_folder
from nodes.simrun.cli import main as sim_main
from tests.interrupt import interruptible

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> Dict[str, Path]:
    """A small run of every stage: bags, a dataset, a model, a noise floor."""
    root = tmp_path_factory.mktemp("outputs")
    bags, data, model = root / "bags", root / "data", root / "model"
    light = ["--quiet", "--no-scan", "--record-hz", "5"]
    assert sim_main(["run", "--trials", "12", "--seed", "4", "--out", str(bags), *light]) == 0
    assert dataset_main(["build", str(bags), "-o", str(data), "--quiet"]) == 0
    train = ["train", str(data), "-o", str(model), "--epochs", "3", "--hidden", "8", "--quiet"]
    assert model_main(train) == 0
    floor = root / "floor.json"
    floor_argv = ["noise-floor", "-o", str(floor), "--conditions", "2", "--repeats", "2"]
    assert model_main([*floor_argv, "--data", str(data)]) == 0
    mpl = root / "mpl"  # a warm matplotlib cache: the limited runs write nothing else
    env = dict(os.environ, MPLCONFIGDIR=str(mpl))
    subprocess.run([sys.executable, "-c", "import matplotlib.pyplot"], env=env, check=True)
    return {"root": root, "bags": bags, "data": data, "model": model, "floor": floor, "mpl": mpl}


def _commands(made: Dict[str, Path], out: Path) -> Dict[str, List[str]]:
    sim = [sys.executable, "-m", "nodes.simrun.cli", "run", "--trials", "2", "--quiet"]
    dataset = [sys.executable, "-m", "dataset.cli"]
    model = [sys.executable, "-m", "model.cli"]
    bag = str(next(made["bags"].glob("straight_*.bag")))
    return {
        "agv-sim run --out": [*sim, "--out", str(out)],
        "agv-dataset build": [*dataset, "build", str(made["bags"]), "-o", str(out), "--quiet"],
        "agv-dataset plot-trial": [*dataset, "plot-trial", bag, "-o", str(out) + ".png"],
        "agv-model train": [*model, "train", str(made["data"]), "-o", str(out), "--epochs", "2"]
        + ["--hidden", "8", "--quiet"],
        "agv-model evaluate": [*model, "evaluate", str(made["model"]), str(made["data"])]
        + ["-o", str(out), "--noise-floor", str(made["floor"])],
        "agv-model noise-floor": [*model, "noise-floor", "-o", str(out) + ".json"]
        + ["--conditions", "2", "--repeats", "2", "--wall", "L"],
    }


def _limit_file_size(size: int):
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))

    return limit


@pytest.mark.parametrize(
    "command, limit",
    [
        ("agv-sim run --out", 4096),
        ("agv-dataset build", 4096),
        ("agv-dataset plot-trial", 4096),
        ("agv-model train", 4096),
        ("agv-model evaluate", 4096),
        ("agv-model noise-floor", 50),
    ],
)
def test_a_full_disk_leaves_no_output_and_one_line(
    made: Dict[str, Path], tmp_path: Path, command: str, limit: int
) -> None:
    """RLIMIT_FSIZE makes every write past ``limit`` bytes fail as a full disk does (EFBIG;
    Python ignores SIGXFSZ)."""
    out = tmp_path / "out"
    argv = _commands(made, out)[command]
    env = dict(os.environ, MPLCONFIGDIR=str(made["mpl"]), PYTHONDONTWRITEBYTECODE="1")
    done = subprocess.run(
        argv,
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=_limit_file_size(limit),
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1, done.stderr[-2000:]
    # progress lines may come first; the failure is the one last line, no traceback
    assert "Traceback" not in done.stderr and lines[-1].endswith("; nothing written"), lines
    assert lines[-1].startswith(command.split()[0] + ": error: ")
    assert list(tmp_path.iterdir()) == [], list(tmp_path.iterdir())


def test_ctrl_c_of_agv_sim_keeps_the_old_run_and_prints_one_line(
    made: Dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "run"
    light = ["--quiet", "--no-scan", "--record-hz", "5"]
    assert sim_main(["run", "--wall", "L", "--trials", "1", "--out", str(out), *light]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    argv = [sys.executable, "-m", "nodes.simrun.cli", "run", "--trials", "400", "--out"]
    proc = subprocess.Popen(
        [*argv, str(out), "--force", *light],
        cwd=ROOT,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=interruptible,
    )
    staging = out / ".agv-sim.partial"
    deadline = time.monotonic() + 120
    # wait on state: the new run has begun writing bags
    while time.monotonic() < deadline and not (staging.is_dir() and any(staging.iterdir())):
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert err.strip().splitlines() == ["agv-sim: interrupted; nothing written"]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_existing_outputs_need_force(
    made: Dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "trial.png"
    png.write_bytes(b"mine")
    bag = str(next(made["bags"].glob("L_*.bag")))
    assert dataset_main(["plot-trial", bag, "-o", str(png)]) == 2
    assert "use --force to replace" in capsys.readouterr().err and png.read_bytes() == b"mine"
    assert dataset_main(["plot-trial", bag, "-o", str(png), "--force"]) == 0
    assert png.read_bytes().startswith(b"\x89PNG")
    floor = tmp_path / "floor.json"
    floor.write_text("mine")
    argv = ["noise-floor", "-o", str(floor), "--conditions", "2", "--repeats", "2", "--wall", "L"]
    assert model_main(argv) == 2
    assert "use --force to replace" in capsys.readouterr().err and floor.read_text() == "mine"
    assert model_main([*argv, "--force"]) == 0 and '"L"' in floor.read_text()


def test_staged_outputs_appear_whole_or_not_at_all(tmp_path: Path) -> None:
    out = tmp_path / "table.json"
    out.write_text("old")
    with pytest.raises(OSError), staged_file(out) as tmp:
        tmp.write_text("half")
        raise OSError(28, "No space left on device")
    assert out.read_text() == "old" and sorted(tmp_path.iterdir()) == [out]
    folder = tmp_path / "report"
    with pytest.raises(KeyboardInterrupt), staged_folder(folder) as tmp:
        (tmp / "a.png").write_bytes(b"x")
        raise KeyboardInterrupt
    assert not folder.exists() and sorted(tmp_path.iterdir()) == [out]
    # what a killed run left (its process is gone) goes; a live run's stays
    dead = out.with_name(".table.partial-999999999.json")
    dead.write_text("killed")
    live = partial_name(out)
    live.write_text("writing")
    remove_stale_partials(out)
    assert not dead.exists() and live.exists()


def test_a_killed_run_s_staging_is_not_read(made: Dict[str, Path], tmp_path: Path) -> None:
    """kill -9 of agv-sim can leave OUT/.agv-sim.partial with finished bags: no tool takes
    them for the run's, and the next run into OUT removes them."""
    import shutil

    from dataset.build import discover

    out = tmp_path / "run"
    shutil.copytree(made["bags"], out)
    staging = out / ".agv-sim.partial"
    staging.mkdir()
    shutil.copy(next(made["bags"].glob("L_*.bag")), staging / "L_00099.bag")
    assert staging / "L_00099.bag" not in discover([out], "*.bag")
    assert len(discover([out], "*.bag")) == len(list(made["bags"].glob("*.bag")))
    argv = ["run", "--trials", "1", "--out", str(out), "--force", "--quiet", "--no-scan"]
    assert sim_main(argv) == 0 and not staging.exists()
