"""Offline tools on the simulator: in-process evaluation, its agents, DDPG training (the only package besides sumo_bridge that runs SUMO)."""
