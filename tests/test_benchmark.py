"""scripts/benchmark.py's command line: parts run alone, CPU time beside wall time, and the record
written only when asked."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "benchmark.py"


def _run(*args):
    return subprocess.run([sys.executable, str(SCRIPT), *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)


@pytest.mark.slow
def test_one_part_runs_alone_by_cpu_time_and_writes_nothing_unless_asked():
    record = ROOT / "results" / "speed.md"
    before = record.read_bytes()
    run = _run("--only", "plant", "--quick", "--repeats", "1", "--substeps", "2000")
    assert run.returncode == 0, run.stderr[-2000:]
    assert "CPU time (wall time in brackets)" in run.stdout
    assert "ns per sub-step" in run.stdout and "DummyVecEnv" not in run.stdout  # one part only
    assert record.read_bytes() == before


@pytest.mark.parametrize(("args", "message"), [
    (("--only", "kernel"), "invalid choice: 'kernel'"),
    (("--only", "cycle", "--against", "HEAD"), "include the part 'plant'"),
    (("--repeats", "0"), "--repeats must be ≥ 1")])
def test_bad_arguments_are_refused_by_name(args, message):
    run = _run(*args)
    assert run.returncode == 2 and message in run.stderr
