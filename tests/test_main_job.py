"""The main job end to end, shortened (few trials, small sweep, 2 epochs), through the same
code path as `bash scripts/main.sh` (marked ``ros``: it runs its own roscore)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import List

import pytest

from pipeline.main_job import main
from tests.interrupt import interruptible

pytestmark = pytest.mark.ros

SHORT = [
    "--campaign-trials",
    "1",
    "--sweep-trials",
    "12",
    "--epochs",
    "2",
    "--floor-conditions",
    "3",
    "--floor-repeats",
    "2",
]


LEGACY = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot"


def promised(root: Path, run: str, legacy: bool) -> List[Path]:
    reports, work, bags = root / "reports" / run, root / "runs" / run, root / "bags" / "runs" / run
    files = [reports / "report.md", reports / "noise_floor.json"]
    for name in ("sweep", "campaign", "legacy") if legacy else ("sweep", "campaign"):
        files += [
            reports / name / f
            for f in (
                "metrics.json",
                "report.md",
                "error_histogram.png",
                "pairplot.png",
                "predicted_vs_actual.png",
                "procedure_2.8.png",
                "procedure_2.5.png",
            )
        ]
        files += [
            work / "data" / name / f for f in ("trials.parquet", "steps.parquet", "dataset.json")
        ]
    files += [reports / n / "controller_precision.png" for n in ("sweep", "campaign")]
    files += [work / "model" / f for f in ("model.pt", "model.ts", "config.json")]
    files += [bags / "campaign" / "straight_00000.bag", bags / "campaign" / "L_00000.bag"]
    files += [bags / "sweep" / "straight_00011.bag", bags / "sweep" / "summary.json"]
    return files


def test_shortened_main_job_writes_every_promised_output(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    legacy = LEGACY.is_dir()  # without the shared data the legacy step is skipped, said so
    argv = ["--root", str(tmp_path), "--run", "short", *SHORT, "--legacy", str(LEGACY)]
    assert main(argv) == 0
    out = capsys.readouterr()
    report = tmp_path / "reports" / "short" / "report.md"
    assert out.out.strip().endswith(str(report))
    for path in promised(tmp_path, "short", legacy):
        assert path.is_file() and path.stat().st_size > 0, path
    for page in (tmp_path / "reports" / "short").rglob("report.md"):
        for link in re.findall(r"\]\(([^)]+)\)", page.read_text()):
            assert (page.parent / link).is_file(), f"{page} links {link}"
    text = report.read_text()
    assert "| campaign | straight |" in text
    assert ("| legacy | straight |" in text) == legacy
    if not legacy:
        assert "no legacy robot data at" in out.err
    # a re-run reuses every finished step
    assert main(argv) == 0
    assert capsys.readouterr().err.count("done before, reusing") == 5


def _ours(marker: str) -> List[int]:
    """PIDs of live processes whose command line mentions ``marker``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if marker in cmd:
                pids.append(int(entry.name))
    return pids


def test_ctrl_c_stops_every_process_and_keeps_finished_steps(tmp_path: Path) -> None:
    argv = [
        sys.executable,
        "-m",
        "pipeline.main_job",
        "--root",
        str(tmp_path),
        "--run",
        "stop",
        "--campaign-trials",
        "3",
        *SHORT[2:],
    ]
    log = tmp_path / "main.log"
    proc = subprocess.Popen(
        argv,
        stderr=log.open("w"),
        stdout=subprocess.DEVNULL,
        start_new_session=True,
        preexec_fn=interruptible,
    )
    bags = tmp_path / "bags" / "runs" / "stop" / "campaign"
    # Wait on state (a finished trial's bag on disk), not on one progress line: the progress
    # printer may skip a count (a fresh clone printed 0/6, then 2/6).
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(bags.glob("*.bag")):
        assert proc.poll() is None, log.read_text()[-2000:]
        time.sleep(0.2)
    assert list(bags.glob("*.bag")), log.read_text()[-2000:]
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends
    assert proc.wait(timeout=90) == 130
    assert "interrupted" in log.read_text()
    time.sleep(1.0)
    assert _ours(str(tmp_path)) == []
    assert list(bags.glob("*.bag")) and not list(bags.glob("*.part"))
