"""Check mode over the whole chain: fresh planner, policy and supervisor fed a run_graph recording's world states
answer every topic identically from tick 0 on; a changed parameter of each node is found at the right tick and
topic; a topic that cannot be compared fails the check and is named. The start-up is where check mode was racy, so
each case runs ten times under --full (once in the quick suite)."""
from __future__ import annotations

import json
import re

import pytest

from recorder_helpers import run_script

pytestmark = pytest.mark.graph
CHAIN = ["st_planner", "ddpg_policy", "supervisor"]
ALL_ANSWERS = "comparing /merge/st_plan, /merge/rl_plan, /merge/jerk_command, /merge/decision"
# the check's own supervisor: a generous deadline, so a slow tick on a loaded machine is not a different decision
GENEROUS = ["--param", "supervisor:input_deadline:=3.0"]


def check(path, *args, timeout=180):
    return run_script("replay.py", path, "--check", *args, timeout=timeout)


def repeats(quick: int):
    """``quick`` runs in the quick suite, ten under --full (marked slow)."""
    return [pytest.param(i) for i in range(quick)] + \
        [pytest.param(i, marks=pytest.mark.slow) for i in range(quick, 10)]


@pytest.mark.parametrize("attempt", repeats(1))
def test_the_unchanged_chain_is_identical_from_tick_0_every_time(chain_recording, attempt):
    """Three checks in the quick suite, ten under --full: each starts the chain afresh (discovery, JIT warm-up)."""
    out = check(chain_recording["path"], "--nodes", *CHAIN, "--limit", "6", *GENEROUS)
    assert out.returncode == 0, f"attempt {attempt}: " + out.stdout + out.stderr
    assert ALL_ANSWERS in out.stdout, out.stdout
    assert "identical: 6 ticks from episode 1 tick 0, every answer on" in out.stdout, out.stdout


@pytest.mark.parametrize("attempt", repeats(1))
@pytest.mark.parametrize("nodes, param, topic", [
    (CHAIN, "st_planner:w5:=20.0", "/merge/st_plan"),
    # the quick suite checks one node; --full each of them
    pytest.param(["ddpg_policy"], "ddpg_policy:rollout_ticks:=3", "/merge/rl_plan", marks=pytest.mark.slow),
    pytest.param(CHAIN, "supervisor:strictly_better:=false", "/merge/decision", marks=pytest.mark.slow),
])
def test_a_changed_parameter_of_each_node_is_found_at_its_tick_and_topic(chain_recording, tmp_path, attempt, nodes,
                                                                       param, topic):
    rules = chain_recording["rules"]
    # the planner's and the policy's plans change at once; the supervisor's rule only where "ST strictly better"
    # decided the recorded tick
    first = rules.index("st_strictly_better") if param.startswith("supervisor") else 0
    report = tmp_path / "report.json"
    out = check(chain_recording["path"], "--nodes", *nodes, "--param", param, *GENEROUS, "--limit", str(first + 3),
                "--report", report)
    assert out.returncode == 1, out.stdout + out.stderr
    assert f"first difference: episode 1 tick {first}\n" in out.stdout, out.stdout
    r = json.loads(report.read_text())
    assert r["ticks"][0]["tick"] == first and topic in {d["topic"] for d in r["ticks"][0]["diffs"]}
    if param.startswith("supervisor"):
        assert re.search(r"rules changed \(recorded -> new\): st_strictly_better -> rl_safe: \d+", out.stdout)
        assert {"recorded": "st_strictly_better", "new": "rl_safe"} == {k: r["rule_changes"][0][k]
                                                                        for k in ("recorded", "new")}


@pytest.mark.parametrize("attempt", repeats(1))
def test_a_topic_no_started_node_publishes_fails_the_check_by_name(chain_recording, attempt):
    out = check(chain_recording["path"], "--nodes", "st_planner", "--compare", "/merge/st_plan", "/merge/rl_plan",
                "--limit", "3", "--start-timeout", "8")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "cannot compare what was asked: /merge/rl_plan, which no started node publishes" in out.stderr
    assert "identical" not in out.stdout


@pytest.mark.parametrize("attempt", repeats(1))
def test_a_node_that_never_answers_fails_the_check_by_topic(chain_recording, attempt):
    """The policy publishes /merge/rl_plan but listens elsewhere: every tick is unanswered on that topic."""
    out = check(chain_recording["path"], "--nodes", "st_planner", "ddpg_policy", "--param",
                "ddpg_policy:world_topic:=/nowhere", "--expect-subscribers", "1", "--tick-timeout", "1.0",
                "--compare", "/merge/st_plan", "/merge/rl_plan", "--limit", "3")
    assert out.returncode == 1, out.stdout + out.stderr
    assert "/merge/rl_plan: no answer on 3 ticks" in out.stdout, out.stdout


def test_field_tolerances_accept_what_they_name_and_nothing_else(chain_recording):
    # a QP regularisation 1e-4 larger than the recorded planner's: the same plans up to the last digits
    args = ["--nodes", "st_planner", "--param", "st_planner:qp_jerk_weight:=0.010001", "--limit", "3"]
    loose = check(chain_recording["path"], *args)
    assert loose.returncode == 1, "exact by default: the last digits differ"
    fields = set(re.findall(r"^  /merge/st_plan (\S+): \d+ ticks$", loose.stdout, re.M))
    assert fields and fields <= {"s", "v", "a", "j", "jerk_command", "cost"}, loose.stdout
    tolerant = check(chain_recording["path"], *args, *[x for f in fields for x in ("--tolerance", f"{f}=1e-3")])
    assert tolerant.returncode == 0, tolerant.stdout + tolerant.stderr
    partial = check(chain_recording["path"], *args, "--tolerance", "/merge/rl_plan:s=1.0")
    assert partial.returncode == 1, "a tolerance of another topic's field must not apply"
