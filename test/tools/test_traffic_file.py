"""A user's traffic models without editing the checkout (--traffic-file): evaluated with worker processes, and a bad
model's own error, naming the file and the field, from the command and from inside a worker."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from merge_world.config import ConfigError

ROOT = Path(__file__).resolve().parents[2]
SPARSE_SLOW = """
sparse_slow:
  headway_min: 3.0
  headway_max: 4.5
  speed: 5.0
  driver: {tau: 0.6, min_gap: 1.0, sigma: 0.0, accel: 2.5, decel: 4.5, emergency_decel: 6.0, length: 4.5}
"""


def evaluate(*args, timeout=300):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "evaluate.py"), "--agent", "st", "--episodes",
                           "2", "--seed", "10000000", "--workers", "2", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_a_user_traffic_model_is_evaluated_by_the_workers(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(SPARSE_SLOW)
    proc = evaluate("--traffic-file", str(f), "--traffic", "sparse_slow")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "st on sparse_slow, seeds 10000000..10000001 (2 episodes)" in proc.stdout


@pytest.mark.parametrize("text, message", [
    (SPARSE_SLOW.replace("headway_min: 3.0", "headway_min: -1.0"), "traffic_models.sparse_slow"),
    (SPARSE_SLOW.replace("sparse_slow:", "heavy:"), "heavy are loaded already (shipped or from another file)"),
    (SPARSE_SLOW.replace("speed: 5.0", "speeed: 5.0"), "speeed"),
])
def test_a_bad_user_model_is_a_usage_error_that_names_the_file_and_the_field(tmp_path, text, message):
    f = tmp_path / "mine.yaml"
    f.write_text(text)
    proc = evaluate("--traffic-file", str(f), "--traffic", "sparse_slow", timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert str(f) in proc.stderr and message in proc.stderr, proc.stderr


def test_a_worker_that_cannot_start_raises_its_own_error(tmp_path, monkeypatch):
    """Not 'the worker processes died': the configuration error itself, from a pool worker's start-up."""
    from merge_offline.evaluation import evaluate as run
    f = tmp_path / "broken.yaml"
    f.write_text(SPARSE_SLOW.replace("headway_max: 4.5", "headway_max: 1.0"))
    monkeypatch.setenv("MERGE_TRAFFIC_FILE", str(f))
    with pytest.raises(ConfigError, match="sparse_slow"):
        run("st", "heavy", 2, 10000000, 2, in_process=False)
