"""The agents the offline tools evaluate, by name: the same core objects the nodes run."""
from __future__ import annotations

from dataclasses import dataclass, field

from gap_planner.gap_seeking import GapSeekingParams, gap_seeking_jerk
from merge_world.config import ConfigError
from merge_world.vehicle import load_vehicle_model
from merge_world.world import WorldSnapshot

AGENTS = ("st", "rl", "combined", "gap_seeking", "product")


@dataclass
class GapSeekingAgent:
    params: GapSeekingParams = field(default_factory=GapSeekingParams)
    name: str = "gap_seeking"

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return gap_seeking_jerk(snapshot, self.params)


class STAgent:
    """The ST planner alone: plan every tick, apply the plan's first jerk (the paper's 'ST Solver' column)."""
    name = "st"

    def __init__(self, config=None):
        self.planner = _st_planner(config)

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.planner.plan(snapshot).jerk_command


class RLAgent:
    """The DDPG policy alone (the paper's 'RL' column): jerk = pi(observation). With a ``switch``
    (ddpg_policy.switching.SwitchingPolicy), the policy of the traffic sensed; on ticks where none fits, the graph's
    rl agent (no ST planner beside the policy) brakes within the limits towards the supervisor's fallback_decel, and
    so does this agent."""
    name = "rl"

    def __init__(self, model_dir=None, switch=None):
        from ddpg_policy.artefact import load_policy
        self.switch = switch
        self.policy = load_policy(model_dir) if switch is None else None
        self.vehicle = load_vehicle_model()
        self.fallback_decel = float(_installed_params("merge_supervisor")["fallback_decel"])
        self.policies_used: dict[str, int] = {}

    def reset(self) -> None:
        self.policies_used = {}
        if self.switch is not None:
            self.switch.reset()

    def act(self, snapshot: WorldSnapshot) -> float:
        if self.switch is None:
            return self.policy(snapshot)
        policy = _switched(self, snapshot)
        if policy is not None:
            return policy(snapshot)
        from merge_world.kinematics import braking_jerk
        return braking_jerk(snapshot.ego.accel, self.fallback_decel, snapshot.dt, self.vehicle.limits)


class CombinedAgent:
    """Algorithm 1: the RL policy, supervised by the ST planner (the paper's 'Combined' column). With a ``switch``,
    the policy of the traffic sensed supervised alike, and ST alone on ticks where none fits ("rl_unavailable")."""
    name = "combined"

    def __init__(self, model_dir=None, st_config=None, supervisor_config=None, switch=None):
        from ddpg_policy.artefact import load_policy
        self.switch = switch
        self.policy = load_policy(model_dir) if switch is None else None
        self.planner = _st_planner(st_config)
        self.cfg = supervisor_config or default_supervisor_config()
        self.vehicle = load_vehicle_model()
        self.rules: dict[str, int] = {}
        self.policies_used: dict[str, int] = {}
        from merge_supervisor.algorithm1 import ProgressLag
        self.lag = ProgressLag()     # the liveness rule's, per episode

    def reset(self) -> None:
        self.rules = {}
        self.policies_used = {}
        self.lag.reset()
        if self.switch is not None:
            self.switch.reset()

    def act(self, snapshot: WorldSnapshot) -> float:
        from merge_supervisor.algorithm1 import decide
        policy = self.policy if self.switch is None else _switched(self, snapshot)
        d = decide(snapshot, policy, self.planner.plan, self.cfg, self.vehicle, self.lag)
        self.rules[d.rule] = self.rules.get(d.rule, 0) + 1
        return d.jerk


def _st_planner(st_config):
    from st_planner.planner import STPlanner
    return STPlanner(st_config or default_st_config())


def _switched(agent, snapshot: WorldSnapshot):
    """The switch's policy for this tick (None: none fits), counted in the agent's policies_used ("none" for none)."""
    name, policy = agent.switch.select(snapshot)
    key = name or "none"
    agent.policies_used[key] = agent.policies_used.get(key, 0) + 1
    return policy


def _switch_params():
    from ddpg_policy.node import PolicyNodeParams
    return PolicyNodeParams(**{k: v for k, v in _installed_params("ddpg_policy").items() if k.startswith("switch_")})


def default_switch_dirs() -> list:
    """The artefact folders of the installed ddpg_policy parameter file's switch_models."""
    from merge_world.config import resolve_path
    return [resolve_path(d, "ddpg_policy.switch_models") for d in _switch_params().switch_models]


def default_switch():
    """The traffic switch as the graph runs it: the ddpg_policy node's installed parameter file's switch_models and
    tolerances."""
    from ddpg_policy.switching import SwitchingPolicy
    return SwitchingPolicy(default_switch_dirs(), _switch_params().switch_params())


def default_model_dir(trained_on: str):
    """The shipped policy for a traffic model (installed: share/ddpg_policy/models/<trained_on>)."""
    from merge_world.config import share_file
    return share_file("ddpg_policy", "models/" + trained_on)


def default_st_config(overrides=None):
    """The ST planner as the graph runs it: the st_planner node's installed parameter file, with the shared vehicle
    model's limits and f-hat; ``overrides`` (planner keys -> values) replace the file's values, checked like them."""
    from st_planner.node import NODE_KEYS
    from st_planner.config import STPlannerConfig
    overrides = dict(overrides or {})
    node_keys = sorted(NODE_KEYS & overrides.keys())
    if node_keys:
        raise ConfigError(f"st_planner: {', '.join(map(repr, node_keys))}: the node's, not its planner's: nothing "
                          "offline")
    params = _installed_params("st_planner")
    return STPlannerConfig.from_dict({**{k: v for k, v in params.items() if k not in NODE_KEYS}, **overrides},
                                     load_vehicle_model())


def default_supervisor_config():
    """Algorithm 1 as the graph runs it: the merge_supervisor node's installed parameter file."""
    from merge_supervisor.algorithm1 import config_from_params
    return config_from_params(_installed_params("merge_supervisor"))


def product_supervisor_config():
    """The product agent's Algorithm 1: the installed merge_supervisor file with the liveness rule on (graph.yaml's
    supervisor_liveness)."""
    import dataclasses
    return dataclasses.replace(default_supervisor_config(), liveness=True)


def courteous_st_config():
    """The installed ST planner with its courtesy on (docs/courtesy.md)."""
    import dataclasses
    return dataclasses.replace(default_st_config(), courtesy=True)


def courteous_supervisor_config():
    """The installed Algorithm 1 with its courtesy check on."""
    import dataclasses
    return dataclasses.replace(default_supervisor_config(), courtesy=True)


def paper_st_config():
    """The paper's planner (no courtesy), with the shared vehicle model's limits and f-hat."""
    from st_planner.config import STPlannerConfig
    return STPlannerConfig.from_dict({}, load_vehicle_model())


def paper_supervisor_config():
    """The paper's Algorithm 1 (no courtesy check)."""
    from merge_supervisor.algorithm1 import SupervisorConfig
    return SupervisorConfig()


def _installed_params(node: str) -> dict:
    from merge_world.config import load_yaml, share_file
    return load_yaml(share_file(node, f"config/{node}.param.yaml"))[node]["ros__parameters"]


def make_agent(name: str, **options):
    """options: st_config, supervisor_config, model_dir (or trained_on: a traffic model whose shipped weights to use),
    switch (True: the traffic switch over the shipped policies instead of one policy)."""
    if name == "st":
        return STAgent(options.get("st_config"))
    if name == "gap_seeking":
        return GapSeekingAgent()
    if name == "product":   # the graph's product agent: the combined agent with the traffic switch and liveness
        agent = CombinedAgent(None, options.get("st_config"), options.get("supervisor_config")
                              or product_supervisor_config(), default_switch())
        agent.name = "product"
        return agent
    if name in ("rl", "combined"):
        if options.get("switch"):
            switch, model_dir = default_switch(), None
        else:
            switch, model_dir = None, options.get("model_dir") or default_model_dir(options.get("trained_on") or "heavy")
        if name == "rl":
            return RLAgent(model_dir, switch)
        return CombinedAgent(model_dir, options.get("st_config"), options.get("supervisor_config"), switch)
    raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}")
