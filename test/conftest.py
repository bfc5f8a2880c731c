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
