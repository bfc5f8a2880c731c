"""Every traffic model of the project: the shipped file, the paper's models under SUMO's IDM and the unseen ones
(sumo_bridge's config/traffic_models*.yaml), for the tools that run them all (the robustness report, the traffic
sensing diagnostic)."""
from __future__ import annotations

import os

from merge_world.config import ConfigError

EXTRA_FILES = ("traffic_models_idm.yaml", "traffic_models_unseen.yaml")   # beside the shipped traffic_models.yaml


def select_traffic(selection: str | None) -> list[str]:
    """The comma-separated ``selection`` of the project's traffic models (None: every one; "slow", the heavy model's
    other name, only when asked for). Adds the extra files to MERGE_TRAFFIC_FILE (a user's files there stay), so
    that this process's simulations and the evaluation workers it starts know them. ConfigError names an unknown model."""
    from merge_world.config import share_file
    from sumo_bridge.scenario import TRAFFIC_FILE_ENV, load_traffic_models
    ours = [str(share_file("sumo_bridge", "config/" + f)) for f in EXTRA_FILES]
    users = [f for f in os.environ.get(TRAFFIC_FILE_ENV, "").split(os.pathsep) if f and f not in ours]
    os.environ[TRAFFIC_FILE_ENV] = os.pathsep.join(ours + users)   # a user's own files stay
    models = load_traffic_models()
    if selection is None:
        return [m for m in models if m != "slow"]
    chosen = [t.strip() for t in selection.split(",") if t.strip()]
    unknown = sorted(set(chosen) - set(models))
    if unknown or not chosen:
        raise ConfigError(f"unknown traffic model(s) {', '.join(unknown) or '(none given)'}; known: "
                          f"{', '.join(m for m in models if m != 'slow')}")
    return chosen
