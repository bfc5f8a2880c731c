"""The agents the offline tools evaluate, by name: the same core objects the nodes run."""
from __future__ import annotations

from dataclasses import dataclass, field

from gap_planner.gap_seeking import GapSeekingParams, gap_seeking_jerk
from merge_world.vehicle import load_vehicle_model
from merge_world.world import WorldSnapshot

AGENTS = ("st", "rl", "combined", "gap_seeking")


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
        from st_planner.planner import STPlanner
        self.planner = STPlanner(config or default_st_config())

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.planner.plan(snapshot).jerk_command


class RLAgent:
    """The DDPG policy alone (the paper's 'RL' column): jerk = pi(observation)."""
    name = "rl"

    def __init__(self, model_dir):
        from ddpg_policy.artefact import load_policy
        self.policy = load_policy(model_dir)

    def reset(self) -> None:
        pass

    def act(self, snapshot: WorldSnapshot) -> float:
        return self.policy(snapshot)


class CombinedAgent:
    """Algorithm 1: the RL policy, supervised by the ST planner (the paper's 'Combined' column)."""
    name = "combined"

    def __init__(self, model_dir, st_config=None, supervisor_config=None):
        from ddpg_policy.artefact import load_policy
        from st_planner.planner import STPlanner
        self.policy = load_policy(model_dir)
        self.planner = STPlanner(st_config or default_st_config())
        self.cfg = supervisor_config or default_supervisor_config()
        self.vehicle = load_vehicle_model()
        self.rules: dict[str, int] = {}
        from merge_supervisor.algorithm1 import ProgressLag
        self.lag = ProgressLag()     # the liveness rule's, per episode

    def reset(self) -> None:
        self.rules = {}
        self.lag.reset()

    def act(self, snapshot: WorldSnapshot) -> float:
        from merge_supervisor.algorithm1 import decide
        d = decide(snapshot, self.policy, self.planner.plan, self.cfg, self.vehicle, self.lag)
        self.rules[d.rule] = self.rules.get(d.rule, 0) + 1
        return d.jerk


def default_model_dir(trained_on: str):
    """The shipped policy for a traffic model (installed: share/ddpg_policy/models/<trained_on>)."""
    from merge_world.config import share_file
    return share_file("ddpg_policy", "models/" + trained_on)


def default_st_config():
    """The ST planner as the graph runs it: the st_planner node's installed parameter file, with the shared vehicle
    model's limits and f-hat."""
    from st_planner.node import NODE_KEYS
    from st_planner.config import STPlannerConfig
    params = _installed_params("st_planner")
    return STPlannerConfig.from_dict({k: v for k, v in params.items() if k not in NODE_KEYS}, load_vehicle_model())


def default_supervisor_config():
    """Algorithm 1 as the graph runs it: the merge_supervisor node's installed parameter file."""
    from merge_supervisor.algorithm1 import config_from_params
    return config_from_params(_installed_params("merge_supervisor"))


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
    """options: st_config, supervisor_config, model_dir (or trained_on: a traffic model whose shipped weights to use)."""
    if name == "st":
        return STAgent(options.get("st_config"))
    if name == "gap_seeking":
        return GapSeekingAgent()
    if name in ("rl", "combined"):
        model_dir = options.get("model_dir") or default_model_dir(options.get("trained_on") or "heavy")
        if name == "rl":
            return RLAgent(model_dir)
        return CombinedAgent(model_dir, options.get("st_config"), options.get("supervisor_config"))
    raise ValueError(f"unknown agent {name!r}; known: {', '.join(AGENTS)}")
