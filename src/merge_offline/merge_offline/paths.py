"""Paths the offline tools write into a checkout's records (runs/, models/): relative to it, never this machine's."""
from __future__ import annotations

from pathlib import Path


def checkout_relative(path, root: Path) -> str:
    """``path`` relative to the checkout ``root`` when it lies inside it, else as given."""
    p = Path(path).resolve()
    return str(p.relative_to(root)) if p.is_relative_to(root) else str(path)
