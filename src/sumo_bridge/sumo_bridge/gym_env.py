"""Gymnasium environment over the same core the bridge node runs: jerk action, the paper's observation and reward."""
from __future__ import annotations

import gymnasium as gym
import numpy as np

from merge_world.courtesy import follower_reaction
from merge_world.observation import PAPER_SPEC, ObservationSpec, build_observation
from merge_world.seeds import training_seed
from .reward import RewardWeights, reward
from .scenario import ScenarioParams
from .simulation import MergeSimulation, Outcome

ENV_ID = "MergeStack/OnRampMerge-v0"


class MergeEnv(gym.Env):
    """One on-ramp merge episode per gymnasium episode.

    reset(seed=k) runs the episode with scenario seed k; reset() without a seed draws the next scenario seed from the
    env's seeded generator, so a seeded first reset makes the whole sequence reproducible.
    """
    metadata = {"render_modes": []}

    def __init__(self, traffic: str = "heavy", scenario: ScenarioParams | None = None,
                 spec: ObservationSpec = PAPER_SPEC, weights: RewardWeights = RewardWeights()):
        self.sim = MergeSimulation(scenario)
        self.traffic = traffic
        self.obs_spec = spec
        self.weights = weights
        self.follower = follower_reaction(self.sim.vehicle.follower)   # the reward's courtesy term reads it
        lim = self.sim.limits
        self.action_space = gym.spaces.Box(np.float32(lim.jerk_min), np.float32(lim.jerk_max), (1,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (spec.size,), np.float32)
        self.episode_seed: int | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        traffic = (options or {}).get("traffic", self.traffic)
        self.episode_seed = int(seed) if seed is not None else training_seed(self.np_random)
        self.sim.reset(traffic, self.episode_seed)
        return build_observation(self.sim.observation, self.obs_spec), {"episode_seed": self.episode_seed, "traffic": traffic}

    def step(self, action):
        jerk = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0],
                             self.action_space.low[0], self.action_space.high[0]))
        res = self.sim.step(jerk)
        imposed = self.follower.of_snapshot(res.snapshot) if self.weights.courtesy > 0 else 0.0
        r = reward(res.outcome, jerk, self.weights, imposed)
        terminated = res.outcome in (Outcome.MERGED, Outcome.CRASHED)
        truncated = res.outcome == Outcome.TIMED_OUT
        info = {"outcome": res.outcome.name.lower(), "applied_jerk": res.applied_jerk}
        if res.done:
            info["metrics"] = self.sim.metrics.as_dict()
        return build_observation(res.observation, self.obs_spec), r, terminated, truncated, info

    def close(self):
        self.sim.close()


def register() -> None:
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="sumo_bridge.gym_env:MergeEnv", max_episode_steps=None)


register()
