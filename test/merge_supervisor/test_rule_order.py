"""One implementation of Algorithm 1's rule order: the supervisor node, fed a tick's inputs as the graph delivers
them (the world state, the policy's rollout, the ST plan; the terminal-state plan in its process, as the shipped
parameter file sets it), decides every recorded tick as the in-process agent (algorithm1.decide) does: the same
rule and the same jerk, bit for bit."""
from __future__ import annotations

import pytest

pytestmark = pytest.mark.graph   # rclpy in this process


@pytest.fixture(scope="module")
def supervisor():
    import rclpy
    from merge_supervisor.node import MergeSupervisor
    from merge_world.config import share_file
    rclpy.init(args=["--ros-args", "--params-file",
                     str(share_file("merge_supervisor", "config/merge_supervisor.param.yaml"))])
    node = MergeSupervisor()
    sent = []

    class Capture:
        def publish(self, msg):
            sent.append(msg)
    node.cmd_pub, node.decision_pub = Capture(), Capture()   # what the node commands, without a graph
    yield node, sent
    node.destroy_node()
    rclpy.try_shutdown()


def recorded_ticks(traffic: str, seed: int, agent, episode_id: int) -> list:
    """The world states of one in-process episode of the combined agent (the ticks the graph would deliver)."""
    from sumo_bridge.episodes import run_episode
    from sumo_bridge.simulation import MergeSimulation
    states = []

    class Recording:
        name = "combined"

        def reset(self):
            agent.reset()

        def act(self, snap):
            states.append(snap)
            return agent.act(snap)
    sim = MergeSimulation()
    try:
        run_episode(sim, Recording(), traffic, seed, episode_id=episode_id)
    finally:
        sim.close()
    return states


@pytest.mark.parametrize("episode, traffic, seed", [(1, "heavy", 0), (2, "low", 2)])   # in episode order
def test_the_node_and_the_in_process_agent_decide_every_tick_alike(supervisor, episode, traffic, seed):
    from merge_offline.agents import make_agent
    from merge_supervisor.algorithm1 import ProgressLag, decide
    from merge_world.ros_io import snapshot_to_msg, speed_profile_msg
    from merge_world.rollout import policy_rollout
    from rclpy.serialization import serialize_message
    node, sent = supervisor
    agent = make_agent("combined", trained_on=traffic)
    rules = {}
    lag = ProgressLag()   # the liveness rule's, carried through the episode as the node carries its own
    for snap in recorded_ticks(traffic, seed, agent, episode):
        expected = decide(snap, agent.policy, agent.planner.plan, agent.cfg, agent.vehicle, lag)
        world = snapshot_to_msg(snap)
        rl = speed_profile_msg(world.header, snap.episode_id, snap.tick, "rl",
                               policy_rollout(snap, agent.policy, agent.cfg.rollout_ticks, agent.vehicle))
        st = speed_profile_msg(world.header, snap.episode_id, snap.tick, "st_planner", agent.planner.plan(snap))
        sent.clear()
        node.on_world(serialize_message(world))
        node.on_rl(rl)
        node.on_st(st)
        cmd = next((m for m in sent if hasattr(m, "reason")), None)
        assert cmd is not None, f"tick {snap.tick}: the node did not decide"
        assert (cmd.reason, cmd.source, cmd.jerk) == (expected.rule, expected.controller, expected.jerk), \
            f"{traffic} seed {seed} tick {snap.tick}"
        rules[expected.rule] = rules.get(expected.rule, 0) + 1
    # the episode exercised the rule order, not one rule
    assert len(rules) >= 2 and "rl_safe" in rules, rules
