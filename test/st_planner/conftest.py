import os
import sys

_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
for p in (os.path.join(_ROOT, "src", "sumo_bridge"), os.path.join(_ROOT, "src", "st_planner")):
    if p not in sys.path:
        sys.path.insert(0, p)
