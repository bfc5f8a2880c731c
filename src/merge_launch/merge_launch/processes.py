"""Node processes: found through the ament index as ``ros2 run`` finds them, started with their log file, tied to
the launcher's life (they die with it, even by kill -9), and stopped as ``ros2 launch`` stops them (SIGINT, then
SIGKILL after a grace period)."""
from __future__ import annotations

import argparse
import ctypes
import os
import re
import signal
import subprocess
import sys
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


PRIORITIES = ("normal", "nice:N", "idle", "fifo:N")
_LEVEL = re.compile(r"-?[0-9]{1,3}")


def priority_problem(text: str, allowed: tuple[str, ...] = PRIORITIES) -> str | None:
    """Why ``text`` is not a CPU priority of ``allowed``, or None: normal (as the launcher), nice:N (N in -20..19,
    added to the launcher's nice value), idle (SCHED_IDLE) or fifo:N (SCHED_FIFO, the real-time class, at N in
    1..99)."""
    kind, sep, level = text.partition(":")
    form = f"{kind}:N" if sep else kind
    if form not in allowed:
        return f"expected {', '.join(allowed)}, got {text!r}"
    if sep:
        lo, hi = (-20, 19) if kind == "nice" else (1, 99)
        if not _LEVEL.fullmatch(level) or not lo <= int(level) <= hi:
            return f"{text!r}: N must be an integer in {lo}..{hi}"
    return None


def priority_arg(*allowed: str):
    """An argparse type for the CPU priorities of ``allowed`` (priority_problem's forms), written as it is applied
    (fifo:010 -> fifo:10)."""
    def parse(text: str) -> str:
        why = priority_problem(text, allowed)
        if why:
            raise argparse.ArgumentTypeError(why)
        kind, sep, level = text.partition(":")
        return f"{kind}:{int(level)}" if sep else kind
    return parse


def priority_refused(priority: str) -> str | None:
    """Why a process of this machine cannot take ``priority`` (fifo:N needs CAP_SYS_NICE or an RLIMIT_RTPRIO of at
    least N, a negative nice CAP_SYS_NICE or RLIMIT_NICE), or None. Asked of a throwaway process, before any node
    starts, so that the run fails at once and says why instead of in each node's start."""
    if priority == "normal":
        return None
    probe = f"from merge_launch.processes import apply_priority; apply_priority({priority!r})"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    if r.returncode == 0:
        return None
    last = (r.stderr.strip().splitlines() or ["?"])[-1]
    need = (f"CAP_SYS_NICE or `ulimit -r` >= {priority[5:]} (limits.conf rtprio), and in a container real-time time "
            f"for its cgroup (cpu.rt_runtime_us)" if priority.startswith("fifo:")
            else "CAP_SYS_NICE or `ulimit -e` (limits.conf nice)")
    return f"{priority} is not permitted to this user here ({last}); it needs {need}"


def apply_priority(priority: str) -> None:
    """The calling thread (and what it starts from now on) at CPU priority ``priority`` (priority_problem's forms).
    At fifo:N it and the threads it starts (the DDS middleware's included) run before every normal process on the
    machine; the kernel's real-time throttling (sched_rt_runtime_us) still leaves the others some CPU."""
    if priority == "idle":
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    elif priority.startswith("nice:"):
        os.nice(int(priority[5:]))
    elif priority.startswith("fifo:"):
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority[5:])))


def priority_preexec(priority: str):
    """A preexec_fn: die with the launcher, at CPU priority ``priority``."""
    def preexec() -> None:
        die_with_launcher()
        apply_priority(priority)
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
    priorities: dict[str, str] = field(default_factory=dict)   # each node's CPU priority, kept for a restart
    stopped: set[str] = field(default_factory=set)    # stopped on purpose (a fault): not a death

    def start(self, name: str, cmd: list[str], priority: str | None = None, log_name: str | None = None) -> None:
        """Start node ``name`` at ``priority`` (None: the one it was first started at, else normal)."""
        priority = priority or self.priorities.get(name, "normal")
        self.log_dir.mkdir(parents=True, exist_ok=True)
        with open(self.log(log_name or name), "w") as out:
            try:
                self.procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                                    preexec_fn=priority_preexec(priority))
            except subprocess.SubprocessError as exc:   # the child's set-up failed: the priority, if it was that
                why = priority_refused(priority)
                raise ConfigError(f"node {name} could not be started"
                                  + (f" at CPU priority {priority}: {why}" if why else f": {exc}")) from None
        self.commands.setdefault(name, cmd)
        self.priorities.setdefault(name, priority)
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
