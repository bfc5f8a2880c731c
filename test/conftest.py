import sys
from pathlib import Path

import pytest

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
