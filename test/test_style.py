"""Style check of the package sources (ament_flake8 + ament_pep257 equivalent, via ruff)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TARGETS = ['roll_predictor', 'test', 'benchmarks', 'setup.py']


def _ruff():
    exe = Path(sys.executable).with_name('ruff')
    if exe.exists():
        return str(exe)
    return shutil.which('ruff')


@pytest.mark.linter
def test_ruff():
    ruff = _ruff()
    if ruff is None:
        pytest.skip('ruff is not installed')
    targets = [t for t in TARGETS if (REPO / t).exists()]
    proc = subprocess.run(
        [ruff, 'check', '--no-cache', '--output-format', 'concise', *targets],
        cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, 'ruff found style problems:\n' + proc.stdout + proc.stderr
