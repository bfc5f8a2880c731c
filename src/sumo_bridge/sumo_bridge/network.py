"""The road network: netconvert turns the plain XML in network/ into a SUMO .net.xml, cached by content hash."""
from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

NETWORK_DIR = Path(__file__).resolve().parent / "network"
NETCONVERT_OPTIONS = ("--no-turnarounds", "true", "--offset.disable-normalization", "true")


def sumo_home() -> Path:
    import sumo  # eclipse-sumo: brings netconvert and the SUMO data files
    return Path(sumo.SUMO_HOME)


def cache_dir() -> Path:
    d = Path(os.environ.get("MERGE_CACHE_DIR", Path.home() / ".cache" / "merge_stack"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def build_network(nodes: Path | None = None, edges: Path | None = None) -> Path:
    """Return the path of the .net.xml for the given plain-XML network, running netconvert only if needed."""
    nodes = nodes or NETWORK_DIR / "merge.nod.xml"
    edges = edges or NETWORK_DIR / "merge.edg.xml"
    for p in (nodes, edges):
        if not p.is_file():
            raise FileNotFoundError(f"network source file missing: {p}")
    digest = hashlib.sha256(nodes.read_bytes() + edges.read_bytes() + " ".join(NETCONVERT_OPTIONS).encode())
    out = cache_dir() / f"merge-{digest.hexdigest()[:16]}.net.xml"
    if out.is_file():
        return out
    home = sumo_home()
    tmp = out.with_suffix(f".tmp{os.getpid()}")
    env = {**os.environ, "SUMO_HOME": str(home)}
    proc = subprocess.run([str(home / "bin" / "netconvert"), "-n", str(nodes), "-e", str(edges), "-o", str(tmp),
                           *NETCONVERT_OPTIONS, "--no-warnings", "true"], capture_output=True, text=True, env=env)
    if proc.returncode != 0 or not tmp.is_file():
        raise RuntimeError(f"netconvert failed ({proc.returncode}): {proc.stderr.strip()[-2000:]}")
    tmp.replace(out)  # atomic: parallel workers never read a half-written file
    return out
