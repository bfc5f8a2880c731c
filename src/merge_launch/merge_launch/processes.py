"""Node processes: found through the ament index as ``ros2 run`` finds them, started with their log file, tied to
the launcher's life (they die with it, even by kill -9), and stopped as ``ros2 launch`` stops them (SIGINT, then
SIGKILL after a grace period)."""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from merge_world.config import ConfigError

from .description import GraphDescription

PR_SET_PDEATHSIG = 1


def executable(package: str, name: str) -> Path:
    """<prefix>/lib/<package>/<name> of an installed package."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        exe = Path(get_package_prefix(package)) / "lib" / package / name
    except PackageNotFoundError:
        raise ConfigError(f"package {package} is not installed (run scripts/setup.sh, source "
                          f"install/setup.bash)") from None
    if not exe.exists():
        raise ConfigError(f"{package}: executable {exe} not built (run scripts/setup.sh)")
    return exe


def node_command(graph: GraphDescription, name: str, overrides: list[str] = (), remaps: list[str] = ()) -> list[str]:
    """The command line of graph node ``name``, with extra NAME:=VALUE ``overrides`` and FROM:=TO ``remaps``."""
    spec = graph.node(name)
    return [str(executable(spec.package, spec.executable)),
            *spec.ros_arguments(f"{Path(graph.source).name}: nodes.{name}", overrides, remaps)]


def die_with_launcher() -> None:
    """In a child before exec: the kernel sends it SIGTERM when the launcher dies, even by kill -9."""
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def priority_preexec(priority: str):
    """A preexec_fn: die with the launcher, at CPU priority ``priority``: normal, nice:N or idle (SCHED_IDLE)."""
    def preexec() -> None:
        die_with_launcher()
        if priority == "idle":
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        elif priority.startswith("nice:"):
            os.nice(int(priority[5:]))
    return preexec


def log_tail(log: Path, lines: int = 12) -> str:
    """The last lines of a node's log, indented, for the console."""
    try:
        text = log.read_text(errors="replace").splitlines()[-lines:]
    except OSError as exc:
        return f"    (cannot read {log}: {exc})"
    return "\n".join("    " + line for line in text)


@dataclass
class Processes:
    """The launcher's node processes by name, each with its log file in ``log_dir``."""
    log_dir: Path
    procs: dict[str, subprocess.Popen] = field(default_factory=dict)
    commands: dict[str, list[str]] = field(default_factory=dict)
    stopped: set[str] = field(default_factory=set)    # stopped on purpose (a fault): not a death

    def start(self, name: str, cmd: list[str], priority: str = "normal", log_name: str | None = None) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        with open(self.log(log_name or name), "w") as out:
            self.procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                                preexec_fn=priority_preexec(priority))
        self.commands.setdefault(name, cmd)
        self.stopped.discard(name)

    def log(self, name: str) -> Path:
        return self.log_dir / f"{name}.log"

    def running(self, name: str) -> bool:
        return name in self.procs and self.procs[name].poll() is None

    def dead(self, exclude: tuple[str, ...] = ()) -> list[str]:
        """Nodes that exited although nobody stopped them."""
        return [n for n, p in self.procs.items() if n not in exclude and n not in self.stopped and p.poll() is not None]

    def signal(self, name: str, sig: int, wait: float = 10.0) -> None:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(sig)
            try:
                p.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()

    def stop(self, names: list[str] | None = None, grace: dict[str, float] | None = None) -> None:
        """SIGINT to every (named) node at once, then wait for each (``grace`` s per node, default 5), then SIGKILL."""
        names = list(self.procs) if names is None else [n for n in names if n in self.procs]
        for n in names:
            if self.procs[n].poll() is None:
                self.procs[n].send_signal(signal.SIGINT)
        for n in names:
            try:
                self.procs[n].wait(timeout=(grace or {}).get(n, 5.0))
            except subprocess.TimeoutExpired:
                self.procs[n].kill()
                self.procs[n].wait()
