"""Where a result came from: the code revision, the command and the date every output of the stack records."""
from __future__ import annotations

import datetime
import hashlib
import os
import shlex
import subprocess
import sys
from pathlib import Path


def code_revision(where: str | os.PathLike | None = None) -> str:
    """``git rev-parse HEAD`` of the checkout ``where`` lies in (default: this package's source, which a symlink
    install leaves in the checkout), with "+dirty" when tracked files differ from it; "unknown" outside a checkout."""
    cwd = Path(where) if where is not None else Path(__file__).resolve().parent
    cwd = cwd if cwd.is_dir() else cwd.parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True, text=True, timeout=5)
        if rev.returncode != 0 or not rev.stdout.strip():
            return "unknown"
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--"], cwd=cwd, capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev.stdout.strip() + ("+dirty" if dirty.returncode == 1 else "")


def provenance(argv: list[str] | None = None) -> dict:
    """The command line, the date (UTC, ISO 8601) and the code revision, for an output's JSON."""
    argv = sys.argv if argv is None else argv
    return {"command": shlex.join([Path(argv[0]).name, *argv[1:]]) if argv else "",
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "code_revision": code_revision()}


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
