"""Recording, an action of a run: the merge_recorder nodes of the description (``recording``), in their own
processes at a lower CPU priority or the recorder inside an agent node's process (``node_class``: no recorder
process is woken per message), started before the graph; after it, the file is closed, the offline scene markers
are drawn into it, and a recording that does not hold the whole run fails it (exit 3)."""
from __future__ import annotations

import datetime
import json
from dataclasses import dataclass, field
from pathlib import Path

from .launch import Action, Run
from .processes import executable, priority_arg

DEFAULT_PRIORITY = "nice:10"   # idle measured no cheaper here, and a saturated machine starves it (docs/benchmarks)
# the recorder in its own process is never real-time: it must not delay the loop it records
record_priority = priority_arg("idle", "nice:N", "normal")


def default_path() -> Path:
    return Path.cwd() / "runs" / "recordings" / (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + ".mcap")


def writable_problem(path: Path) -> str | None:
    """Why the recording cannot be written at ``path`` (checked before the graph starts), or None."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "ab"):
            pass
    except OSError as exc:
        return f"cannot write the recording {path}: {exc.strerror or exc}"
    return None


def recording_problem(path: Path, results: list[dict]) -> str | None:
    """Why the recording does not hold the run (truncated, unreadable, world states or results missing, messages
    the recorder counted as lost), or None."""
    from merge_recorder.mcap_io import RecordingError, load_recording
    try:
        rec = load_recording(path)
    except (RecordingError, OSError) as exc:
        return str(exc)
    counts = rec.counts()
    worlds, expected = counts.get("/merge/world_state", 0), sum(r["ticks"] for r in results)
    if worlds < expected:
        return f"{path} holds {worlds} of the run's {expected} world states"
    if counts.get("/merge/episode_result", 0) < len(results):
        return f"{path} holds {counts.get('/merge/episode_result', 0)} of the run's {len(results)} episode results"
    lost = {k: v for k, v in json.loads(rec.metadata.get("recorder", {}).get("lost_messages", "{}")).items() if v}
    if lost:
        return f"the recorder lost messages: {lost}"
    return None


@dataclass
class Recording(Action):
    observer = True   # a lost recording fails the run at the end (exit 3), not the graph
    path: Path
    run_info: dict                       # recorded as the run's metadata (traffic, seed, episodes, agent)
    host: str = ""                       # agent node whose process hosts the recorder; "" its own process
    priority: str = DEFAULT_PRIORITY     # CPU priority of recording nodes in their own processes
    live_markers: bool = False           # scene_markers beside the graph, else drawn into the file afterwards
    names: list[str] = field(default_factory=list)

    def prepare(self, run: Run) -> None:
        """Start the recording nodes before the graph. The bridge waits for min_subscribers, which counts them; the
        recorder subscribes the world state only once it sees the agents and the other recording nodes
        (wait_for_graph), so it has discovered every publisher of the graph before tick 0."""
        problem = writable_problem(self.path)
        if problem:
            raise SystemExit(problem)
        self.names = list(run.graph.recording) + (["scene_markers"] if self.live_markers else [])
        recorders = [n for n in self.names if run.graph.node(n).executable == "recorder_node"]
        run.world_readers += len(self.names)
        # the recorders subscribe to the results too: counting only one reader, a recorder's could stand for the
        # launcher's
        run.result_readers += len(recorders)
        info = [f"output:={self.path}", f"config_dir:={Path(run.graph.source).parent}",
                *(f"{k}:={v}" for k, v in self.run_info.items()),
                f"wait_for_graph:={len(run.agent_nodes) + len(self.names) - 1}"]
        for name in self.names:   # registered at once, so that any later failure still stops them
            params = info if name in recorders else []
            if self.host and name in recorders:
                run.wrappers[self.host] = lambda cmd, params=[*params, *run.overrides.get(name, [])]: \
                    container_command(run, self.host, params, cmd)
                continue
            run.processes.start(name, run.command(name, params), self.priority)
        where = f"the recorder in {self.host}'s process" if self.host else f"priority {self.priority}"
        print(f"recording to {self.path} ({', '.join(self.names)}, {where})", flush=True)

    def finish(self, run: Run, results: list[dict]) -> str | None:
        """After the graph stopped: SIGINT, the recorder drains and closes the file (summary, footer); then the
        offline scene markers are added to it; then the file is checked against the run."""
        run.processes.stop([n for n in self.names if n in run.processes.procs],
                           grace={n: 10.0 for n in self.names})
        if not self.live_markers:
            from merge_recorder.mcap_io import RecordingError
            from merge_recorder.offline_markers import add_scene_markers
            try:
                done = add_scene_markers(self.path)
                print(f"scene markers: {done['added']} MarkerArrays added to {self.path} in "
                      f"{done['seconds']:.1f} s" + (f" ({done['reason']})" if done.get("reason") else ""), flush=True)
            except (RecordingError, OSError) as exc:
                print(f"scene markers not added (the recording is unchanged): {exc}", flush=True)
        problem = recording_problem(self.path, results)
        return f"recording lost: {problem}" if problem else None


def container_command(run: Run, host: str, recorder_params: list[str], cmd: list[str]) -> list[str]:
    """Node ``host`` and the recorder in one process: recording_container HOST_CLASS recorder params --ros-args
    <the node's own ROS arguments>."""
    return [str(executable("merge_recorder", "recording_container")), run.graph.node(host).node_class,
            *recorder_params, *cmd[1:]]

