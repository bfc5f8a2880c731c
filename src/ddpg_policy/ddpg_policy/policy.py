"""The deployable DDPG policy: observation (20 floats) -> jerk (m/s^3). Torch and numpy only (no stable-baselines3).

:class:`JerkActor` is the network: Linear(20, 400)-ReLU-Linear(400, 300)-ReLU-Linear(300, 1)-Tanh, the tanh output
mapped affinely onto [jerk_min, jerk_max]; the same math as SB3's DDPG/TD3 actor followed by ``unscale_action``
(and as SB3's SAC actor's deterministic action, tanh of the Gaussian mean).

:class:`TorchPolicy` evaluates it per tick. A torch call on a single 20-vector costs about 70 us (median, one
thread; its tail reaches milliseconds on a busy machine), so the policy keeps the weights as float32 numpy arrays
and does the three matrix products in numpy (about 20 us a call, equal to the torch module within 1e-5);
:meth:`TorchPolicy.act_torch` runs the torch module itself, for verification.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from torch import nn

from merge_world.observation import PAPER_SPEC, ObservationSpec, build_observation
from merge_world.world import WorldSnapshot


class JerkActor(nn.Module):
    """Deterministic actor: MLP with ReLU hidden layers, tanh output scaled to the jerk limits."""

    def __init__(self, obs_size: int = 20, hidden_sizes: Sequence[int] = (400, 300),
                 jerk_min: float = -5.0, jerk_max: float = 5.0):
        super().__init__()
        if not jerk_min < jerk_max:
            raise ValueError(f"need jerk_min < jerk_max, got {jerk_min}, {jerk_max}")
        self.obs_size = int(obs_size)
        self.hidden_sizes = tuple(int(h) for h in hidden_sizes)
        self.jerk_min, self.jerk_max = float(jerk_min), float(jerk_max)
        sizes = (self.obs_size, *self.hidden_sizes, 1)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        h = obs
        for layer in self.layers[:-1]:
            h = torch.relu(layer(h))
        u = torch.tanh(self.layers[-1](h))
        # SB3's unscale_action: low + (u + 1) / 2 * (high - low)
        return self.jerk_min + 0.5 * (u + 1.0) * (self.jerk_max - self.jerk_min)

    def expected_shapes(self) -> dict[str, tuple[int, ...]]:
        return {k: tuple(v.shape) for k, v in self.state_dict().items()}


class TorchPolicy:
    """Deterministic jerk policy over the paper's observation. ``act`` is fast and allocation-light."""

    def __init__(self, actor: JerkActor, spec: ObservationSpec = PAPER_SPEC, metadata: dict | None = None):
        if actor.obs_size != spec.size:
            raise ValueError(f"actor input size {actor.obs_size} != observation size {spec.size}")
        self.actor = actor.eval()
        self.spec = spec
        self.metadata = dict(metadata or {})
        self.jerk_min, self.jerk_max = actor.jerk_min, actor.jerk_max
        # numpy copies: W as (in, out) so that h @ W is one BLAS gemv per layer
        self._weights = [(np.ascontiguousarray(layer.weight.detach().cpu().numpy().T, dtype=np.float32),
                          np.ascontiguousarray(layer.bias.detach().cpu().numpy(), dtype=np.float32))
                         for layer in actor.layers]
        self._half = np.float32(0.5 * (self.jerk_max - self.jerk_min))
        self._mid = np.float32(0.5 * (self.jerk_max + self.jerk_min))

    # ------------------------------------------------------------------ per tick
    def act(self, obs: np.ndarray) -> float:
        """Jerk (m/s^3) for one observation vector of ``spec.size`` floats."""
        x = np.asarray(obs, dtype=np.float32)
        if x.shape != (self.spec.size,):
            raise ValueError(f"observation must have shape ({self.spec.size},), got {x.shape}")
        return float(self._forward(x)[0])

    def act_snapshot(self, snapshot: WorldSnapshot) -> float:
        """Jerk (m/s^3) for a world snapshot (builds the observation with this policy's spec)."""
        return float(self._forward(build_observation(snapshot, self.spec))[0])

    def __call__(self, snapshot: WorldSnapshot) -> float:
        return self.act_snapshot(snapshot)

    def act_batch(self, obs: np.ndarray) -> np.ndarray:
        """Jerks for a (n, size) batch of observations, shape (n,)."""
        x = np.asarray(obs, dtype=np.float32)
        if x.ndim != 2 or x.shape[1] != self.spec.size:
            raise ValueError(f"observations must have shape (n, {self.spec.size}), got {x.shape}")
        return self._forward(x)[:, 0]

    def _forward(self, x: np.ndarray) -> np.ndarray:
        h = x
        last = len(self._weights) - 1
        for i, (w, b) in enumerate(self._weights):
            h = h @ w
            h += b
            if i < last:
                np.maximum(h, 0.0, out=h)
        np.tanh(h, out=h)
        # mid + half * tanh == low + (tanh + 1) / 2 * (high - low)
        h *= self._half
        h += self._mid
        if not np.isfinite(h).all():
            raise ValueError("policy produced a non-finite jerk: the observation has non-finite values")
        return h

    # ------------------------------------------------------------------ reference
    @torch.no_grad()
    def act_torch(self, obs: np.ndarray) -> np.ndarray:
        """The torch module's output for one observation or a batch (for checking the numpy path)."""
        x = torch.as_tensor(np.asarray(obs, dtype=np.float32))
        return self.actor(x).numpy()[..., 0]

    def __repr__(self) -> str:
        src = self.metadata.get("traffic_model", "?")
        return (f"TorchPolicy(obs={self.spec.name}, hidden={self.actor.hidden_sizes}, "
                f"jerk=[{self.jerk_min:g}, {self.jerk_max:g}], traffic={src})")

