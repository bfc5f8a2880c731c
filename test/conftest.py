import os
import sys
from pathlib import Path

import pytest

# a ROS domain of this test run's own (held while it runs): concurrent runs on the machine do not see each other
if "ROS_DOMAIN_ID" not in os.environ:
    from merge_world.ros_io import claim_domain_id
    os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())

# graph tests import their helpers by module name
sys.path.insert(0, str(Path(__file__).parent / "graph"))


@pytest.fixture(scope="module")
def ros(request):
    """A plain rclpy node for the test module to publish, subscribe and spin with (graph tests)."""
    import rclpy
    rclpy.init()
    node = rclpy.create_node("test_" + request.module.__name__.rsplit(".", 1)[-1])
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


@pytest.fixture(scope="session")
def chain_recording(tmp_path_factory):
    """One combined-agent episode (heavy, seed 0) recorded by run_graph.py, as scripts/run.sh records
    (inside the supervisor's process); check mode's, the recorder's and the run report's tests read it (recorded once
    per test run)."""
    import json
    import subprocess

    from graph_helpers import ROOT
    from merge_recorder.mcap_io import Decoders, load_recording
    folder = tmp_path_factory.mktemp("chain")
    out, summary = folder / "combined.mcap", folder / "combined.json"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--agent", "combined",
                           "--traffic", "heavy", "--episodes", "1", "--seed", "0", "--record", str(out),
                           "--json", str(summary),
                           "--markers", "none", "--deadline", "5.0", "--param", "supervisor:input_deadline:=3.0",
                           "--timeout", "200"],
                          capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    rec = load_recording(out)
    d = Decoders(rec)
    rules = [d.decode(m).rule for m in rec.on("/merge/decision")]
    return {"path": out, "rules": rules, "stdout": proc.stdout, "run": json.loads(summary.read_text())}
