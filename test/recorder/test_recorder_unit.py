"""The recorder's pieces without DDS: schema text, truncated/corrupt files and their repair, scene markers, and the
episode metrics recomputed from world states against the simulation's own."""
from __future__ import annotations

import math

import pytest
from mcap.records import Schema
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from merge_interfaces.msg import EpisodeResult, JerkCommand, SpeedProfile, VehicleState, WorldState
from rclpy.serialization import serialize_message
from visualization_msgs.msg import Marker

from merge_recorder.mcap_io import RecordingError, load_recording, message_definition, scan
from recorder_helpers import run_script

TYPES = ["merge_interfaces/msg/WorldState", "merge_interfaces/msg/SpeedProfile", "merge_interfaces/msg/JerkCommand",
         "merge_interfaces/msg/EpisodeResult", "merge_interfaces/msg/MergeDecision", "rosgraph_msgs/msg/Clock",
         "visualization_msgs/msg/MarkerArray", "rcl_interfaces/msg/Log", "rcl_interfaces/msg/ParameterEvent"]


def world(tick: int, n: int = 3) -> WorldState:
    m = WorldState(episode_id=2, tick=tick, dt=0.2, merge_s=150.0, goal_s=220.0, sensor_range=125.0)
    m.header.frame_id = "map"
    m.header.stamp.sec = tick // 5
    m.ego = VehicleState(id="ego", x=-30.0, y=-5.0, s=100.0 + tick, speed=10.0, accel=0.5, length=5.0)
    m.vehicles = [VehicleState(id=f"hw{i:04d}", x=float(10 * i), y=0.0, s=160.0 + 10 * i, speed=7.0, accel=-0.1,
                               length=5.0, on_ego_path=True) for i in range(n)]
    return m


@pytest.mark.parametrize("type_name", TYPES)
def test_schema_text_decodes_with_mcap_ros2(type_name):
    text = message_definition(type_name)
    assert text.count("=" * 80) == text.count("\nMSG: ")
    from merge_recorder.mcap_io import import_message_type
    cls = import_message_type(type_name)
    msg = world(7) if cls is WorldState else cls()
    decoder = DecoderFactory().decoder_for("cdr", Schema(id=1, name=type_name, encoding="ros2msg",
                                                         data=text.encode()))
    out = decoder(serialize_message(msg))
    if cls is WorldState:
        assert out.tick == 7 and out.header.frame_id == "map" and out.ego.s == 107.0
        assert [v.id for v in out.vehicles] == ["hw0000", "hw0001", "hw0002"]


def write_file(path, n_messages: int = 60, chunk_size: int = 2000, finish: bool = True) -> list[int]:
    """A recorder-like file: schema, channel, messages (zstd chunks of ~chunk_size bytes), metadata.
    Returns the cumulative message count at the end of each chunk."""
    f = open(path, "wb")
    w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
    w.start(profile="ros2", library="test")
    w.add_metadata("run", {"scenario": "test"})
    sid = w.register_schema("merge_interfaces/msg/WorldState", "ros2msg",
                            message_definition("merge_interfaces/msg/WorldState").encode())
    cid = w.register_channel("/merge/world_state", "cdr", sid)
    for k in range(n_messages):
        w.add_message(cid, log_time=1_000_000_000 + k * 200_000_000, data=serialize_message(world(k)),
                      publish_time=1_000_000_000 + k * 200_000_000, sequence=k)
    if finish:
        w.finish()
    f.close()
    r = scan(path)
    return r


def test_complete_file_reads_back(tmp_path):
    r = write_file(tmp_path / "a.mcap")
    assert r.complete and len(r.messages) == 60 and r.chunks > 3
    rec = load_recording(tmp_path / "a.mcap")
    assert [m.sequence for m in rec.messages] == list(range(60))


@pytest.mark.parametrize("level", [1, 9])
def test_chunks_are_compressed_at_the_chosen_zstd_level(tmp_path, monkeypatch, level):
    import mcap.writer
    import zstandard
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    from merge_recorder.mcap_io import use_zstd_level
    monkeypatch.setattr(mcap.writer, "zstandard", mcap.writer.zstandard)   # undone after the test
    use_zstd_level(level)
    path = tmp_path / "z.mcap"
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=1 << 16, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(TYPES[0], "ros2msg", message_definition(TYPES[0]).encode())
        cid = w.register_channel("/merge/world_state", "cdr", sid)
        for k in range(400):
            w.add_message(cid, log_time=k, data=serialize_message(world(k, n=12)), publish_time=k, sequence=k)
        w.finish()
    chunks = [r for r in StreamReader(str(path), emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) > 1 and all(c.compression == "zstd" for c in chunks)
    for c in chunks:
        raw = zstandard.decompress(c.data)
        assert len(raw) == c.uncompressed_size
        assert c.data == zstandard.ZstdCompressor(level=level).compress(raw)
        assert c.data != zstandard.ZstdCompressor(level=19).compress(raw)
    assert len(load_recording(path).messages) == 400


def test_sequence_gaps_count_lost_messages_of_a_single_publisher():
    from merge_recorder.recorder_node import SequenceGaps
    g = SequenceGaps()
    assert g.update("/a", 1, [1, 2, 3]) == 0
    assert g.update("/a", 1, [4, 7, 8]) == 2          # 5 and 6 never arrived
    assert g.update("/a", 1, [10]) == 1               # across batches too
    assert g.update("/a", 1, [1, 2]) == 0             # a restarted publisher numbers from 1 again
    assert g.update("/b", 2, [5, 1, 6, 2]) == 0       # two publishers interleave: not checked
    g.forget()                                        # paused: what was published meanwhile is not lost
    assert g.update("/a", 1, [50, 51]) == 0
    assert g.update("/c", 1, [None]) == 0             # an RMW without sequence numbers
    assert g.lost == {"/a": 3} and g.unchecked == {"/b", "/c"}


def test_recording_container_names_bad_arguments_and_an_unloadable_host():
    from merge_recorder.recording_container import load_node_class, parse
    from merge_world.config import ConfigError
    host, params = parse(["rc", "merge_supervisor.node:MergeSupervisor", "output:=a.mcap", "seed:=3",
                          "--ros-args", "-p", "mode:=st"])
    assert host == "merge_supervisor.node:MergeSupervisor" and params == ["output:=a.mcap", "seed:=3"]
    with pytest.raises(ConfigError, match="MODULE:CLASS"):
        parse(["rc", "output:=a.mcap"])
    with pytest.raises(ConfigError, match="NAME:=VALUE, got seed"):
        parse(["rc", "merge_supervisor.node:MergeSupervisor", "seed"])
    with pytest.raises(ConfigError, match="cannot load the host node merge_supervisor.node:NoSuchNode"):
        load_node_class("merge_supervisor.node:NoSuchNode")


def test_truncated_file_reports_what_is_readable_and_repair_recovers_it(tmp_path):
    full = tmp_path / "full.mcap"
    write_file(full, finish=False)   # as after a kill -9: no chunk in progress, no summary, no footer
    data = full.read_bytes()
    complete = scan(full)
    assert not complete.complete and len(complete.messages) > 0
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) - 300])   # and the last chunk cut in the middle
    r = scan(cut)
    assert 0 < len(r.messages) < len(complete.messages) and r.chunks == complete.chunks - 1
    with pytest.raises(RecordingError) as exc:
        load_recording(cut)
    text = str(exc.value)
    assert f"Readable: {len(r.messages)} messages in {r.chunks} complete chunk(s)" in text
    assert "repair_mcap.py" in text and "log time" in text
    out = tmp_path / "fixed.mcap"
    res = run_script("repair_mcap.py", cut, out, timeout=30)
    assert res.returncode == 0, res.stderr
    assert f"recovered {len(r.messages)} messages in {r.chunks} chunks" in res.stdout
    fixed = load_recording(out)
    assert fixed.complete and [m.data for m in fixed.messages] == [m.data for m in r.messages]
    assert fixed.metadata["run"] == {"scenario": "test"} and fixed.metadata["repair"]["source_complete"] == "false"


def test_corrupt_chunk_stops_reading_before_it(tmp_path):
    from mcap.reader import make_reader
    path = tmp_path / "c.mcap"
    good = write_file(path)
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    third = chunks[2]
    before = 0
    with open(path, "rb") as f:   # messages in the first two chunks
        reader = make_reader(f)
        before = sum(1 for _, _, m in reader.iter_messages() if m.log_time < third.message_start_time)
    data = bytearray(path.read_bytes())
    data[third.chunk_start_offset + third.chunk_length // 2] ^= 0xFF   # inside the third chunk's data
    path.write_bytes(bytes(data))
    r = scan(path)
    assert not r.complete and r.error and r.chunks == 2
    assert len(r.messages) == before < len(good.messages)
    assert [m.sequence for m in r.messages] == list(range(before))  # a clean prefix
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        load_recording(path)


def test_not_an_mcap_file(tmp_path):
    p = tmp_path / "x.mcap"
    p.write_bytes(b"hello world, not mcap at all")
    with pytest.raises(RecordingError):
        load_recording(p)
    res = run_script("repair_mcap.py", p, tmp_path / "y.mcap", timeout=30)
    assert res.returncode == 2 and "not an MCAP file" in res.stderr


def test_scene_markers_draw_cars_and_plans():
    from merge_recorder.scene_markers_node import GREEN, WHITE, scene_markers
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    path = sim.route().path   # the route the bridge publishes
    sim.close()
    w = world(10)
    x, y = path.xy(w.ego.s)
    w.ego.x, w.ego.y = x, y
    plan = SpeedProfile(episode_id=2, tick=10, planner="st", feasible=True)
    plan.s = [w.ego.s + 2.0 * i for i in range(10)]
    arr = scene_markers(w, {"/merge/st_plan": plan, "/merge/rl_plan": None}, path)
    ms = arr.markers
    assert ms[0].action == Marker.DELETEALL
    cubes = [m for m in ms if m.ns == "vehicles"]
    assert len(cubes) == 1 + len(w.vehicles) and all(m.type == Marker.CUBE for m in cubes)
    ego = cubes[0]
    assert (ego.color.r, ego.color.g, ego.color.b) == pytest.approx(GREEN[:3], abs=1e-6)
    assert math.hypot(ego.pose.position.x - x, ego.pose.position.y - y) == pytest.approx(2.5, abs=0.1)
    for m, v in zip(cubes[1:], w.vehicles):
        assert (m.color.r, m.color.g, m.color.b) == pytest.approx(WHITE[:3])
        assert (m.pose.position.x, m.pose.position.y) == pytest.approx((v.x - 2.5, v.y))
    lines = [m for m in ms if m.ns == "plans"]
    assert len(lines) == 1 and lines[0].type == Marker.LINE_STRIP and len(lines[0].points) == 10
    for p, s in zip(lines[0].points, plan.s):
        assert (p.x, p.y) == pytest.approx(path.xy(s))
    assert all(m.header.frame_id == "map" for m in ms)
    # a plan of another episode is not drawn
    plan.episode_id = 1
    assert not [m for m in scene_markers(w, {"/merge/st_plan": plan}, path).markers if m.ns == "plans"]


@pytest.mark.parametrize("policy,traffic,seed,outcome", [("gap", "heavy", 2, 1), ("accel", "heavy", 5, 2),
                                                          ("brake", "low", 1, 3), ("late", "medium", 4, None)])
def test_metrics_from_world_states_equal_the_simulations(policy, traffic, seed, outcome):
    """What the bridge would publish (states 0..N-1 and commands), recomputed, equals the simulation's metrics."""
    from merge_recorder.episode_metrics import Tolerances, compare, recompute
    from gap_planner.gap_seeking import gap_seeking_jerk
    from merge_world.kinematics import braking_jerk
    from merge_world.ros_io import snapshot_to_msg
    from sumo_bridge.simulation import MergeSimulation
    sim = MergeSimulation()
    snap = sim.reset(traffic, seed)
    states, commands = [], []
    try:
        while True:
            states.append(snapshot_to_msg(snap))
            jerk = {"gap": lambda: float(gap_seeking_jerk(snap)), "accel": lambda: 5.0, "brake": lambda: -5.0,
                    "late": lambda: None if snap.tick % 4 == 3 else float(gap_seeking_jerk(snap))}[policy]()
            if jerk is None:   # no command: the bridge's brake fallback
                jerk = braking_jerk(snap.ego.accel, 2.0, snap.dt, sim.limits)
            else:
                commands.append(JerkCommand(episode_id=snap.episode_id, tick=snap.tick, jerk=jerk))
            step = sim.step(jerk)
            snap = step.snapshot
            if step.done:
                break
        m = sim.metrics
    finally:
        sim.close()
    if outcome is not None:
        assert int(m.outcome) == outcome
    res = EpisodeResult(episode_id=m.episode_id, outcome=int(m.outcome), ticks=m.ticks,
                        time_to_merge=float(m.time_to_merge), mean_abs_jerk=float(m.mean_abs_jerk),
                        min_gap=float(m.min_gap), max_highway_brake=float(m.max_highway_brake),
                        initial_speed=float(m.initial_speed), imposed_max_brake=float(m.imposed.imposed_max_brake),
                        hard_braking_cars=m.imposed.hard_braking_cars, imposed_at_limit=m.imposed.imposed_at_limit,
                        follower_standstill=m.imposed.follower_standstill)
    r = recompute(states, commands, sim.limits, sim.params.time_limit, imposed_rule=sim.params.imposed_braking)
    assert compare(res, r, Tolerances()) == []
    assert r.ticks == m.ticks and r.mean_abs_jerk == pytest.approx(m.mean_abs_jerk, abs=1e-9)


def test_a_recording_of_another_definition_is_refused_by_name(tmp_path):
    """A WorldState recorded with another definition of the type (an older or newer merge_interfaces) would be
    misread by the installed class: the metrics and the replay refuse it, exit 2, naming the type."""
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="test")
        other = message_definition("merge_interfaces/msg/WorldState").replace("float64 dt", "float32 dt", 1)
        assert other != message_definition("merge_interfaces/msg/WorldState")
        sid = w.register_schema("merge_interfaces/msg/WorldState", "ros2msg", other.encode())
        cid = w.register_channel("/merge/world_state", "cdr", sid)
        for k in range(5):
            w.add_message(cid, log_time=k, data=serialize_message(world(k)), publish_time=k, sequence=k)
        w.finish()
    for script, args in (("recording_metrics.py", []), ("replay.py", ["--rate", "100"])):
        proc = run_script(script, path, *args)
        assert proc.returncode == 2, (script, proc.stdout, proc.stderr)
        assert "recorded with another definition than the installed one" in proc.stdout + proc.stderr, script
