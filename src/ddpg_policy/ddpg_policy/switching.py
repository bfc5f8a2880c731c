"""The shipped policies behind the traffic-sensing switch (merge_world.traffic_sensing): each artefact names the
traffic it was trained on (metadata.json ``traffic_model`` and ``traffic_signature``); per tick, the switch picks the
policy whose training traffic is nearest to what the ego has seen, or none."""
from __future__ import annotations

import os

from merge_world.traffic_sensing import PolicySwitch, SwitchParams, TrafficEstimate, TrafficSignature
from merge_world.world import WorldSnapshot

from .artefact import ArtefactError, load_policy, read_metadata


def traffic_signature(meta: dict, where: str) -> TrafficSignature:
    """An artefact's training traffic, from its metadata (ArtefactError when absent or malformed)."""
    if "traffic_signature" not in meta:
        raise ArtefactError(f"{where}: metadata.json has no traffic_signature (the training traffic's speed and "
                            f"headway range), which the traffic switch needs")
    try:
        return TrafficSignature.from_dict(meta["traffic_signature"], f"{where}: traffic_signature")
    except ValueError as exc:
        raise ArtefactError(str(exc)) from None


class SwitchingPolicy:
    """Policies by training traffic model, and the switch that chooses among them per tick."""

    def __init__(self, model_dirs: list[str | os.PathLike], params: SwitchParams = SwitchParams()):
        self.policies, catalog = {}, {}
        for d in model_dirs:
            meta = read_metadata(d)
            name = str(meta.get("traffic_model", ""))
            if not name or name in self.policies:
                raise ArtefactError(f"{d}: traffic_model {name!r} is missing or names another switched policy's "
                                    f"traffic too")
            catalog[name] = traffic_signature(meta, str(d))
            self.policies[name] = load_policy(d)
        if not self.policies:
            raise ArtefactError("the traffic switch needs at least one policy folder")
        self.switch = PolicySwitch(catalog, params)

    def reset(self) -> None:
        self.switch.reset()

    def select(self, snap: WorldSnapshot, estimate: TrafficEstimate | None = None):
        """(name, policy) for this tick's world state, or (None, None) when no policy fits the traffic seen;
        ``estimate``: the tick stream's own (PolicySwitch.observe)."""
        name = self.switch.observe(snap, estimate)
        return name, (self.policies[name] if name is not None else None)
