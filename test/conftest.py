import sys
from pathlib import Path

# graph tests import their helpers by module name
sys.path.insert(0, str(Path(__file__).parent / "graph"))
