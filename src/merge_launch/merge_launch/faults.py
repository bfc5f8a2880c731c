"""Fault injection, actions of a run: a node killed, stopped or restarted at a run tick (``--fault``), and a topic
routed through a lossy, delaying fault_relay node between a node and the graph (``--relay``)."""
from __future__ import annotations

import signal
from dataclasses import dataclass, field

from .launch import Action, Run
from .processes import node_command

FAULT_ACTIONS = ("kill", "stop", "restart")
RELAY_KEYS = {"drop": "drop_fraction", "delay": "delay", "jitter": "delay_jitter", "seed": "seed"}


def parse_fault(spec: str) -> dict:
    """ACTION:NODE@TICK -> {action, node, tick, done_at}; ValueError names what is wrong."""
    action, _, rest = spec.partition(":")
    node, _, tick = rest.partition("@")
    if action not in FAULT_ACTIONS or not node or not tick.isdigit():
        raise ValueError(f"--fault {spec!r}: expected ACTION:NODE@TICK with ACTION one of {', '.join(FAULT_ACTIONS)}")
    return {"action": action, "node": node, "tick": int(tick), "done_at": None}


def parse_relay(spec: str, topic_types: dict[str, str]) -> dict:
    """NODE:in|out:TOPIC[:k=v,...] -> {node, direction, topic, params}; ValueError names what is wrong."""
    parts = spec.split(":", 3)
    if len(parts) < 3 or parts[1] not in ("in", "out") or parts[2] not in topic_types:
        raise ValueError(f"--relay {spec!r}: expected NODE:in|out:TOPIC[:k=v,...] with TOPIC one of "
                         f"{', '.join(topic_types)}")
    params = {}
    for kv in (parts[3].split(",") if len(parts) > 3 and parts[3] else []):
        k, _, v = kv.partition("=")
        if k not in RELAY_KEYS:
            raise ValueError(f"--relay {spec!r}: unknown key {k!r} (known: {', '.join(RELAY_KEYS)})")
        params[RELAY_KEYS[k]] = v
    return {"node": parts[0], "direction": parts[1], "topic": parts[2], "params": params}


@dataclass
class Faults(Action):
    """kill (SIGKILL), stop (SIGINT) or restart (SIGINT, then its original command) a node at a run tick."""
    faults: list[dict]
    needs_ticks = True

    def on_tick(self, run: Run, tick: int) -> None:
        for f in self.faults:
            if f["done_at"] is None and tick >= f["tick"]:
                self.apply(run, f)
                f["done_at"] = tick
                print(f"fault: {f['action']} {f['node']} at run tick {tick}", flush=True)

    @staticmethod
    def apply(run: Run, f: dict) -> None:
        procs = run.processes
        if f["node"] not in procs.procs:
            raise SystemExit(f"--fault {f['action']}:{f['node']}: no such node in this graph "
                             f"({', '.join(procs.procs)})")
        if f["action"] in ("kill", "stop"):
            procs.signal(f["node"], signal.SIGKILL if f["action"] == "kill" else signal.SIGINT)
            procs.stopped.add(f["node"])
        else:  # restart: a fresh process with the node's original command (a host comes back without the recorder:
            # it would open the recording afresh and lose what was written)
            procs.signal(f["node"], signal.SIGINT)
            procs.start(f["node"], procs.commands.get(f["node"]) or procs.procs[f["node"]].args,
                        log_name=f"{f['node']}.restart")


@dataclass
class Relays(Action):
    """Each relay: the node's topic is remapped to a side name, and a fault_relay node carries it between that and
    the graph's name ("out": what the node publishes; "in": what it receives)."""
    relays: list[dict]
    topic_types: dict[str, str]
    names: list[str] = field(default_factory=list)

    def prepare(self, run: Run) -> None:
        for i, r in enumerate(self.relays):
            side = r["topic"] + ("/raw" if r["direction"] == "out" else "/faulty")
            run.remaps.setdefault(r["node"], []).append(f"{r['topic']}:={side}")
            src, dst = (side, r["topic"]) if r["direction"] == "out" else (r["topic"], side)
            params = [f"input_topic:={src}", f"output_topic:={dst}", f"type:={self.topic_types[r['topic']]}",
                      *(f"{k}:={v}" for k, v in r["params"].items())]
            name = f"relay_{i}"
            run.processes.start(name, node_command(run.graph, "fault_relay", params, [f"__node:=fault_relay_{i}"]))
            self.names.append(name)
