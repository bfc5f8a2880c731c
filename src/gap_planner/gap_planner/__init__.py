"""An IDM-style gap-following speed planner: a drop-in replacement for st_planner (docs/interface.md)."""
