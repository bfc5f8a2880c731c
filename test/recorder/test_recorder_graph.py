"""The recorder in a short live graph: every topic with decodable schemas and the run metadata, a clean close on
SIGINT, recovery after kill -9, replay (rate, as fast as consumed), check mode and the recomputed metrics."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from merge_interfaces.msg import SpeedProfile, WorldState
from rclpy.qos import QoSProfile, ReliabilityPolicy

from graph_helpers import spin_until, start_node, stop
from merge_recorder.mcap_io import load_recording, scan
from merge_world.ros_io import input_qos
from recorder_helpers import (WORLD, clean_shm, gentle_planner, run_script, start_bridge, start_recorder, stop_all,
                              wait_exit)

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BOGUS = "/recorder_test/bogus:no_such_pkg/msg/Nope"   # a topic of an unknown type: skipped and listed
TOPICS = ["/merge/world_state:merge_interfaces/msg/WorldState", "/merge/jerk_command:merge_interfaces/msg/JerkCommand",
          "/merge/episode_result:merge_interfaces/msg/EpisodeResult", "/merge/st_plan:merge_interfaces/msg/SpeedProfile",
          "/merge/markers:visualization_msgs/msg/MarkerArray", "/clock:rosgraph_msgs/msg/Clock", BOGUS]



@pytest.fixture(scope="module")
def recording(ros, tmp_path_factory):
    """One episode (low traffic, seed 3, 110 ticks) of the bridge + the ST agent alone (publish_command) + scene
    markers, recorded from the start; the recorder stopped with SIGINT afterwards."""
    out = tmp_path_factory.mktemp("rec") / "episode.mcap"
    t0 = time.monotonic()
    rec = start_recorder(ros, out, topics=json.dumps(TOPICS), wait_for_graph=2, log_name="rec_graph")
    markers = start_node("merge_recorder", "scene_markers_node", log_name="rec_markers")
    st = start_node("st_planner", "st_planner_node", {"publish_command": True},
                    params_file="package://st_planner/config/st_planner.param.yaml", log_name="rec_st")
    bridge = start_bridge("low", 3, min_subscribers=3)
    try:
        assert wait_exit(bridge, 40.0) == 0, "the bridge did not finish its episode (log/test/rec_bridge.log)"
        time.sleep(0.3)
    finally:
        stop_all(bridge, st, markers)
        rec_rc = stop(rec)
    return {"path": out, "recorder_rc": rec_rc, "seconds": time.monotonic() - t0}


def test_recording_has_every_topic_decodable_schemas_and_metadata(recording):
    rec = load_recording(recording["path"])
    counts = rec.counts()
    for t in ("/merge/world_state", "/merge/jerk_command", "/merge/st_plan", "/merge/episode_result", "/clock",
              "/merge/markers"):
        assert counts.get(t, 0) > 0, f"{t} not recorded: {counts}"
    assert counts["/merge/world_state"] == counts["/merge/st_plan"] == counts["/merge/jerk_command"] == 110
    assert counts["/merge/episode_result"] == 1
    # every schema is ros2msg text that mcap_ros2 decodes, for every recorded message
    with open(recording["path"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
        decoded = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            decoded[channel.topic] = decoded.get(channel.topic, 0) + 1
            if channel.topic == "/merge/world_state" and msg.tick == 5:
                assert msg.header.frame_id == "map" and msg.ego.id == "ego" and len(msg.vehicles) > 0
        assert decoded == counts
    ticks = [m.tick for m in (rec_decode(rec, "/merge/world_state"))]
    assert ticks == list(range(110)), "the recorder missed world states"
    md = rec.metadata
    for name in ("run", "config_files", "models", "bridge_parameters", "recorder"):
        assert name in md, f"metadata {name} missing: {list(md)}"
    run = md["run"]
    assert run["code_revision"] and not run["code_revision"].startswith("unknown")
    assert "tick:" in run["scenario"] and run["recorder_start_time"]
    assert {"package://sumo_bridge/config/sumo_bridge.param.yaml", "package://sumo_bridge/config/scenario.yaml",
            "package://merge_world/config/vehicle_model.yaml"} <= set(md["config_files"])
    assert json.loads(md["bridge_parameters"]["seed"]) == 3
    assert json.loads(md["bridge_parameters"]["traffic_model"]) == "low"
    skipped = json.loads(md["recorder"]["skipped_topics"])
    assert any(k.startswith("/recorder_test/bogus") for k in skipped), skipped
    assert json.loads(md["recorder"]["lost_messages"]) == {}
    assert "/merge/world_state" not in json.loads(md["recorder"]["loss_unchecked_topics"])   # one publisher


def rec_decode(rec, topic):
    from merge_recorder.mcap_io import Decoders
    d = Decoders(rec)
    return [d.decode(m) for m in rec.on(topic)]


def test_sigint_closes_the_file_with_summary_and_footer(recording):
    assert recording["recorder_rc"] == 0
    data = recording["path"].read_bytes()
    assert data[-8:] == b"\x89MCAP0\r\n"
    r = scan(recording["path"], keep_messages=False)
    assert r.complete and not r.error
    with open(recording["path"], "rb") as f:
        stats = make_reader(f).get_summary().statistics
    assert stats.message_count == len(r.messages) and stats.chunk_count == r.chunks >= 1


def test_offline_markers_are_drawn_from_the_recorded_world_states_and_plans(recording, tmp_path):
    """run_graph's default: the recording made without the marker node gets /merge/markers after the run, one array
    per world state at its log time, with the same cars as the live node drew and that tick's own ST plan."""
    from merge_recorder.mcap_io import Decoders, write_recording
    from merge_recorder.offline_markers import add_scene_markers
    from merge_world.ros_io import path_from_route
    live = load_recording(recording["path"])
    plain = tmp_path / "no_markers.mcap"
    without = [m for m in live.messages if m.topic != "/merge/markers"]
    live_markers = live.on("/merge/markers")
    live.messages = without
    write_recording(live, plain)
    done = add_scene_markers(plain)
    assert done["added"] == 110
    rec = load_recording(plain)
    counts = rec.counts()
    assert counts["/merge/markers"] == counts["/merge/world_state"] == 110
    assert sum(counts.values()) == len(without) + 110, "a recorded message was lost in the rewrite"
    assert rec.metadata["scene_markers"]["arrays"] == "110" and "run" in rec.metadata
    d = Decoders(rec)
    worlds = {m.log_time: d.decode(m) for m in rec.on("/merge/world_state")}
    plans = {d.decode(m).tick: d.decode(m) for m in rec.on("/merge/st_plan")}
    routes = rec.on("/merge/route")
    assert len(routes) == 1, "the bridge's latched route is recorded once"
    path = path_from_route(d.decode(routes[0]))
    live_by_tick = {}
    for m in live_markers:
        arr = d.decode(m)
        label = [x for x in arr.markers if x.ns == "label"][0].text
        live_by_tick[int(label.split()[3])] = arr
    for m in rec.on("/merge/markers"):
        arr, world = d.decode(m), worlds[m.log_time]   # at the log time of the world state it draws
        cubes = [(x.pose.position.x, x.pose.position.y) for x in arr.markers if x.ns == "vehicles"]
        assert len(cubes) == 1 + len(world.vehicles)
        if world.tick in live_by_tick:
            assert cubes == [(x.pose.position.x, x.pose.position.y)
                             for x in live_by_tick[world.tick].markers if x.ns == "vehicles"]
        line = [x for x in arr.markers if x.ns == "plans"]
        assert len(line) == 1 and len(line[0].points) == len(plans[world.tick].s)
        assert (line[0].points[-1].x, line[0].points[-1].y) == pytest.approx(path.xy(plans[world.tick].s[-1]))
    assert add_scene_markers(plain)["added"] == 0, "markers must not be added twice"


def test_offline_markers_leave_a_truncated_recording_unchanged(recording, tmp_path):
    from merge_recorder.mcap_io import RecordingError
    from merge_recorder.offline_markers import add_scene_markers
    cut = tmp_path / "cut.mcap"
    data = recording["path"].read_bytes()
    cut.write_bytes(data[:len(data) // 2])
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        add_scene_markers(cut)
    assert cut.read_bytes() == data[:len(data) // 2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap"]


def test_metrics_recomputed_from_the_world_states_equal_the_recorded(recording):
    out = run_script("recording_metrics.py", recording["path"], timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 episode result(s) compared, 0 failing" in out.stdout
    assert "merged/merged" in out.stdout


@pytest.mark.slow   # test_replay_check.py holds check mode in the quick suite
def test_check_mode_identical_with_the_recorded_parameters(recording):
    out = run_script("replay.py", recording["path"], "--check", "--limit", "60", timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "identical: 60 ticks" in out.stdout


@pytest.mark.slow
def test_check_mode_reports_a_changed_parameter(recording):
    out = run_script("replay.py", recording["path"], "--check", "--param", "st_planner:w5:=20.0", "--stop-at-first",
                     timeout=60)
    assert out.returncode == 1, out.stdout + out.stderr
    assert "first difference: episode 1 tick" in out.stdout
    assert "/merge/st_plan" in out.stdout and "recorded" in out.stdout and " vs new " in out.stdout


def test_replay_at_rate_republishes_every_world_state(ros, recording):
    got: list[WorldState] = []
    # deep queue: at --rate 10 the 110 states come faster than a Python test node takes them
    sub = ros.create_subscription(WorldState, "/merge/world_state", got.append,
                                  QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE))
    try:
        proc = subprocess.Popen([sys.executable, "scripts/replay.py", str(recording["path"]),
                                 "--rate", "10", "--topics", "/merge/world_state", "/clock"],
                                cwd=str(rec_root()), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert spin_until(ros, lambda: proc.poll() is not None, 30), "replay did not finish"
        spin_until(ros, lambda: len(got) >= 110, 2)
        out = proc.stdout.read()
    finally:
        ros.destroy_subscription(sub)
    assert proc.returncode == 0, out
    assert [m.tick for m in got] == list(range(110)), out


def test_replay_as_fast_as_consumed_waits_for_the_planner(ros, recording):
    plans: list[SpeedProfile] = []
    sub = ros.create_subscription(SpeedProfile, "/merge/st_plan", plans.append, input_qos(transient_local=True))
    n0 = ros.count_subscribers("/merge/world_state")
    st = start_node("st_planner", "st_planner_node", params_file="package://st_planner/config/st_planner.param.yaml", log_name="rec_st2")
    try:
        # the planner subscribes to the world state once its plan has a reader: this test's, the only one until the
        # replay starts (otherwise the replay's reader could open it, and this one match a moment too late)
        assert spin_until(ros, lambda: ros.count_subscribers("/merge/world_state") > n0, 30)
        proc = subprocess.Popen([sys.executable, "scripts/replay.py", str(recording["path"]),
                                 "--as-fast-as-consumed", "--topics", "/merge/world_state", "/clock"],
                                cwd=str(rec_root()), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        assert spin_until(ros, lambda: proc.poll() is not None, 40), "replay did not finish"
        out = proc.stdout.read()
    finally:
        ros.destroy_subscription(sub)
        stop(st)
    assert proc.returncode == 0, out
    assert "not answered" not in out, out
    assert sorted({p.tick for p in plans}) == list(range(110))


def rec_root():
    from graph_helpers import ROOT
    return ROOT


FLUSH_PERIOD, TAKE_PERIOD = 0.3, 0.2
# the recorder gets a world state a little after this test does (another process, a loaded machine): the bound
# below is measured from when this test saw each tick, less this much
ARRIVAL_SLACK = 0.15


def test_kill9_leaves_complete_chunks_that_repair_recovers(ros, tmp_path):
    """After a kill -9 the file holds everything but the last flush_period + take_period (the recorder's documented
    bound): every world state this test saw earlier than that before the kill is recovered, in order."""
    out = tmp_path / "killed.mcap"
    seen: list[int] = []
    seen_at: dict[int, float] = {}
    rec = start_recorder(ros, out, flush_period=FLUSH_PERIOD, take_period=TAKE_PERIOD, log_name="rec_kill9")
    arrivals = ros.create_subscription(WorldState, WORLD, lambda m: seen_at.setdefault(m.tick, time.monotonic()),
                                       QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    remove_planner = gentle_planner(ros, seen)
    bridge = start_bridge("heavy", 1, min_subscribers=3, log_name="rec_bridge_k9")
    try:
        assert spin_until(ros, lambda: len(seen) >= 1, 25), "no world state"
        t_first = time.monotonic()
        spin_until(ros, lambda: time.monotonic() - t_first > 2.0, 5)
        t_kill = time.monotonic()
        rec.send_signal(signal.SIGKILL)
        rec.wait()
    finally:
        stop(bridge)
        remove_planner()
        ros.destroy_subscription(arrivals)   # the module's later tests count the world state's subscribers
        clean_shm()
    truncated = scan(out)
    assert not truncated.complete and len(truncated.messages) > 0
    # the tools refuse it with how much is readable and the repair command
    for script in ("replay.py", "recording_metrics.py"):
        res = run_script(script, out, timeout=30)
        assert res.returncode == 2, res.stdout + res.stderr
        assert "truncated or corrupt" in res.stderr and "repair_mcap.py" in res.stderr
        assert f"Readable: {len(truncated.messages)} messages" in res.stderr
    fixed = tmp_path / "fixed.mcap"
    res = run_script("repair_mcap.py", out, fixed, timeout=30)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"recovered {len(truncated.messages)} messages in {truncated.chunks} chunks" in res.stdout
    rep = load_recording(fixed)
    assert rep.complete and len(rep.messages) == len(truncated.messages) > 0
    from merge_recorder.mcap_io import Decoders
    dec = Decoders(rep)
    ticks = [dec.decode(m).tick for m in rep.on(WORLD)]
    due = sorted(k for k, t in seen_at.items() if t < t_kill - FLUSH_PERIOD - TAKE_PERIOD - ARRIVAL_SLACK)
    assert len(due) >= 5, f"too few ticks before the bound to test it: {due}"
    assert ticks == list(range(len(ticks))) and set(due) <= set(ticks), (due, ticks)
    assert rep.counts().get("/merge/world_state", 0) > 0 and "run" in rep.metadata and "repair" in rep.metadata
    with open(fixed, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert sum(1 for _ in reader.iter_decoded_messages()) == len(rep.messages)


def test_a_recorder_stopped_while_the_graph_goes_on_closes_at_once(ros, tmp_path):
    """The graph never falls quiet, so the drain must end on catching up with the signal, not on drain_timeout."""
    out = tmp_path / "stopped_mid_run.mcap"
    seen: list[int] = []
    rec = start_recorder(ros, out, drain_timeout=20.0, log_name="rec_mid_run")
    remove_planner = gentle_planner(ros, seen)
    bridge = start_bridge("heavy", 1, min_subscribers=2, log_name="rec_bridge_mid")
    try:
        assert spin_until(ros, lambda: len(seen) >= 20, 25), "no world states"
        tick_at_stop = seen[-1]
        rec.send_signal(signal.SIGINT)
        t_stop = time.monotonic()
        spin_until(ros, lambda: rec.poll() is not None, 15)
        took = time.monotonic() - t_stop
        n_after = len(seen)
        spin_until(ros, lambda: len(seen) > n_after + 5, 10)
        assert len(seen) > n_after + 5, "the graph stopped with the recorder"
    finally:
        stop(bridge)
        remove_planner()
    assert rec.returncode == 0 and took < 5.0, f"recorder took {took:.1f} s to close (drain_timeout 20 s)"
    r = load_recording(out)
    assert r.complete
    ticks = [m.tick for m in rec_decode(r, "/merge/world_state")]
    assert ticks and max(ticks) >= tick_at_stop   # nothing published before the signal is lost


def call_trigger(node, name: str):
    from std_srvs.srv import Trigger
    cli = node.create_client(Trigger, name)
    try:
        assert spin_until(node, cli.service_is_ready, 10.0), f"{name} not served"
        fut = cli.call_async(Trigger.Request())
        assert spin_until(node, fut.done, 10.0), f"{name} did not answer"
        return fut.result()
    finally:
        node.destroy_client(cli)


def test_pause_unsubscribes_and_resume_records_again(ros, tmp_path):
    """Paused: no subscription left (the graph pays nothing), nothing recorded; resumed: recording goes on."""
    out = tmp_path / "paused.mcap"
    seen: list[int] = []
    rec = start_recorder(ros, out, log_name="rec_pause")
    remove_planner = gentle_planner(ros, seen)
    bridge = start_bridge("heavy", 2, min_subscribers=2, log_name="rec_bridge_pause")
    try:
        assert spin_until(ros, lambda: len(seen) >= 10, 25), "no world states"
        n_subs = ros.count_subscribers(WORLD)
        r = call_trigger(ros, "/recorder/pause")
        assert r.success, r.message
        assert call_trigger(ros, "/recorder/pause").success is False      # twice: refused, named
        paused_from = seen[-1]
        assert spin_until(ros, lambda: ros.count_subscribers(WORLD) == n_subs - 1, 5.0)
        assert spin_until(ros, lambda: len(seen) >= paused_from + 15, 15)
        paused_to = seen[-1]
        assert call_trigger(ros, "/recorder/resume").success
        assert spin_until(ros, lambda: ros.count_subscribers(WORLD) == n_subs, 5.0)
        resumed_at = seen[-1]
        assert spin_until(ros, lambda: len(seen) >= resumed_at + 15, 15)
        last = seen[-1]
    finally:
        stop(bridge)
        remove_planner()
        assert stop(rec) == 0
    r = load_recording(out)
    ticks = {m.tick for m in rec_decode(r, "/merge/world_state")}
    assert set(range(0, 10)) <= ticks                       # before the pause
    assert not ticks & set(range(paused_from + 2, paused_to - 1))   # while paused (a tick of slack each side)
    assert set(range(resumed_at + 3, last - 3)) <= ticks    # after the resume, once matched
    pauses = json.loads(r.metadata["recorder"]["pauses"])
    assert len(pauses) == 1 and pauses[0][0] < pauses[0][1]
    assert json.loads(r.metadata["recorder"]["lost_messages"]) == {}   # what went by while paused is not lost


def test_messages_the_recorder_could_not_keep_are_counted_as_lost(ros, tmp_path):
    """A burst larger than the recorder's queue (depth 5, taken every 0.5 s): DDS keeps the newest 5, and the gap in
    the publisher's sequence numbers is reported: recorded + lost = published."""
    from std_msgs.msg import String
    out = tmp_path / "burst.mcap"
    topic = "/recorder_test/burst"
    pub = ros.create_publisher(String, topic, QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    rec = start_recorder(ros, out, topics=json.dumps([f"{topic}:std_msgs/msg/String", f"{WORLD}:merge_interfaces/msg/WorldState"]),
                         depth=5, take_period=0.5, log_name="rec_burst")
    try:
        assert spin_until(ros, lambda: pub.get_subscription_count() > 0, 10.0)
        # the recorder's best-effort reader drops what comes before it has matched this writer in turn (a race of
        # discovery, not a loss it could see: the first message it takes starts the count)
        spin_until(ros, lambda: False, 1.0)
        pub.publish(String(data="first"))
        spin_until(ros, lambda: False, 1.2)            # taken
        for k in range(100):
            pub.publish(String(data=f"burst {k}"))
        spin_until(ros, lambda: False, 1.2)
    finally:
        assert stop(rec) == 0
        ros.destroy_publisher(pub)
    r = load_recording(out)
    recorded = r.counts().get(topic, 0)
    lost = json.loads(r.metadata["recorder"]["lost_messages"]).get(topic, 0)
    assert recorded < 101 and lost > 0, (recorded, lost)
    assert recorded + lost == 101


def test_the_recorder_inside_the_supervisor_process_records_every_tick(chain_recording):
    """run_graph.py --record (the combined agent's default: --record-in supervisor): no recorder process; the
    supervisor's process (recording_container) records every topic of the graph at every tick, with the run's
    metadata, and closes the file."""
    assert "the recorder in supervisor's process" in chain_recording["stdout"]
    ticks = chain_recording["run"]["episodes"][0]["ticks"]
    r = load_recording(chain_recording["path"])
    assert r.complete
    counts = r.counts()
    for topic in ("/merge/world_state", "/merge/st_plan", "/merge/rl_plan", "/merge/decision", "/merge/jerk_command"):
        assert counts.get(topic) == ticks, (topic, counts, ticks)
    assert counts["/merge/episode_result"] == 1 and counts["/clock"] >= ticks
    md = r.metadata
    assert json.loads(md["recorder"]["lost_messages"]) == {}
    assert md["run"]["seed"] == "0" and json.loads(md["bridge_parameters"]["seed"]) == 0


def test_record_in_names_a_node_that_cannot_host_the_recorder():
    from graph_helpers import ROOT
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--record-in", "st_planner",
                           "--episodes", "1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "st_planner: graph.yaml gives it no node_class" in proc.stderr
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "run_graph.py"), "--record-in", "gap_planner",
                           "--episodes", "1"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "gap_planner: not a node of agent combined" in proc.stderr
