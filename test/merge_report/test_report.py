"""The run report: a recording of the graph (check mode's own fixture: one combined-agent episode recorded by
run_graph.py) and evaluate --json results (2 episodes per agent) become one HTML file that headless Chromium
renders with its figures; the numbers in it are the recording's and the JSON's; bad inputs end with exit code 2
and a message naming the file and the problem."""
from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "recorder"))   # the recorder tests' helpers

from graph_helpers import ROOT  # noqa: E402
from recorder_helpers import run_script  # noqa: E402

pytestmark = pytest.mark.graph
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def chromium():
    """Chromium, installed by scripts/setup_chromium.sh where it is missing; a machine where it cannot be installed
    fails the tests that need it (with apt's reason), it does not skip them."""
    proc = subprocess.run(["bash", str(ROOT / "scripts" / "setup_chromium.sh")], capture_output=True, text=True,
                          timeout=900)
    exe = shutil.which("chromium")
    if proc.returncode != 0 or exe is None:
        pytest.fail(f"headless Chromium is needed to render the report and could not be installed "
                    f"(scripts/setup_chromium.sh exit {proc.returncode}):\n{proc.stderr[-3000:]}")
    return exe


def chromium_args(exe: str, tmp: Path) -> list[str]:
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", f"--user-data-dir={tmp / 'chr'}"]


def dump_dom(exe: str, html: Path, tmp: Path) -> str:
    """The DOM as Chromium has it after loading the file."""
    dom = subprocess.run([*chromium_args(exe, tmp), "--dump-dom", html.as_uri()], capture_output=True, text=True,
                         timeout=60)
    assert dom.returncode == 0, dom.stderr[-2000:]
    return dom.stdout


def screenshot(exe: str, html: Path, tmp: Path, height: int = 2400) -> np.ndarray:
    """The first ``height`` pixels of the page, 1100 wide, as an RGB array."""
    from PIL import Image
    shot = tmp / (html.stem + "-screenshot.png")
    scr = subprocess.run([*chromium_args(exe, tmp), f"--screenshot={shot}", f"--window-size=1100,{height}",
                          html.as_uri()], capture_output=True, text=True, timeout=60)
    assert scr.returncode == 0 and shot.is_file(), scr.stderr[-2000:]
    return np.asarray(Image.open(shot).convert("RGB")).astype(int)


def assert_not_blank(img: np.ndarray) -> None:
    """Text, tables and drawn figures. The figures are what makes a page colourful: the recording's report with its
    images removed rendered 4% non-white pixels and 760 colourful ones (its two links); with them, 9% and 130,000."""
    non_white = float((img.min(axis=2) < 235).mean())
    colourful = int(((img.max(axis=2) - img.min(axis=2)) > 60).sum())
    assert img.std() > 20 and non_white > 0.06 and colourful > 20_000, \
        f"the page looks blank or without its figures: std {img.std():.1f}, non-white {non_white:.1%}, " \
        f"colourful pixels {colourful}"


def embedded_pngs(html: str) -> dict[str, bytes]:
    """figure id -> the PNG of its data URI (each decodes and is a PNG of a plausible size)."""
    from PIL import Image
    out = {}
    for fig_id, data in re.findall(r'<figure id="fig-([^"]+)"><img [^>]*src="data:image/png;base64,([^"]+)"', html):
        png = base64.b64decode(data, validate=True)
        assert png.startswith(PNG_MAGIC), fig_id
        w, h = Image.open(io.BytesIO(png)).size
        assert w >= 400 and h >= 150, (fig_id, w, h)
        out[fig_id] = png
    return out


def section_ids(html: str) -> dict[str, str]:
    return dict(re.findall(r'<section id="([^"]+)" class="([^"]+)">', html))


# ------------------------------------------------------------------------------------------------- a recording
UNRECORDED_TICK = 100_000


@pytest.fixture(scope="module")
def recording_report(chain_recording, tmp_path_factory):
    """The report of the recording, with the PNGs beside it (--png-dir without a folder)."""
    from merge_report.cli import main
    out = tmp_path_factory.mktemp("report") / "run.html"
    assert main([str(chain_recording["path"]), "-o", str(out), "--png-dir", "--ticks",
                 f"0,20,{UNRECORDED_TICK}"]) == 0
    return out


def test_the_recording_report_renders_with_its_sections_and_figures(recording_report, chromium, tmp_path):
    html = recording_report.read_text()
    assert section_ids(html) == {"summary": "summary", "episode-1": "episode"}
    figs = embedded_pngs(html)
    assert set(figs) == {"summary-outcomes", "summary-distributions", "summary-rules", "episode-1-st",
                         "episode-1-motion", "episode-1-rules"}
    # --png-dir without a folder: the same PNGs beside the report
    beside = recording_report.with_name("run_figures")
    assert {p.stem: p.read_bytes() for p in beside.glob("*.png")} == figs
    dom = dump_dom(chromium, recording_report, tmp_path)
    assert 'id="episode-1"' in dom and 'id="summary"' in dom and dom.count("data:image/png;base64,") == 6
    assert_not_blank(screenshot(chromium, recording_report, tmp_path))


def test_the_report_holds_the_recordings_numbers(recording_report, chain_recording):
    html = recording_report.read_text()
    rules = Counter(chain_recording["rules"])   # the recorded decisions, one a tick
    ticks = len(chain_recording["rules"])
    # recorded (/merge/episode_result) and recomputed (world states) tick counts, both the decisions' count
    assert f"<tr><td>ticks</td><td>{ticks}</td><td>{ticks}</td></tr>" in html
    for rule, n in rules.items():
        assert f"<tr><td>{rule}</td><td>{n} ({100 * n / ticks:.1f}%)</td></tr>" in html, rule
    assert "recorded and recomputed differ" not in html and "<td>yes</td>" in html   # they agree
    from merge_recorder.mcap_io import load_recording
    assert load_recording(chain_recording["path"]).complete   # the report did not touch the recording


def test_the_ticks_drawn_and_the_ticks_an_episode_did_not_record(recording_report, chain_recording):
    from merge_report.recording import EpisodeTrace
    from merge_report.report import chosen_ticks
    ticks = len(chain_recording["rules"])
    html = recording_report.read_text()
    assert "S-T diagram at ticks 0, 20: " in html   # --ticks 0,20,UNRECORDED_TICK
    assert f"ticks not recorded in this episode ({ticks} recorded): {UNRECORDED_TICK}" in html
    z = np.zeros(7)
    ep = EpisodeTrace(1, 0.2, 144.8, 211.46, np.array([0, 1, 2, 3, 5, 6, 7]), z, z, z)   # tick 4 lost
    assert chosen_ticks(ep, None, 3) == ([0, 2, 5], [])     # evenly spaced over the recorded ticks, the first one
    assert chosen_ticks(ep, None, 50) == ([0, 1, 2, 3, 5, 6, 7], [])
    assert chosen_ticks(ep, [6, 4, 9, 6], 3) == ([6], [4, 9])   # in the order asked, each once


# ------------------------------------------------------------------------------------------------- evaluate --json
def paired_row(evaluation: Path, agent: str) -> str:
    """The paired table's row of ``agent``, computed here from the JSON: mean |jerk| minus ST's on each seed."""
    docs = {d["agent"]: {e["seed"]: e for e in d["per_episode"]} for d in json.loads(evaluation.read_text())}
    dj = [docs[agent][s]["mean_abs_jerk"] - docs["st"][s]["mean_abs_jerk"] for s in docs["st"]]
    smoother = sum(d < 0 for d in dj)
    return f"<tr><td>{agent}</td><td>{len(dj)}</td><td>{np.mean(dj):.3f}</td><td>{smoother} / {len(dj)}</td>"


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory):
    """scripts/evaluate.py --agent all: rl, st and combined on the same 2 seeds."""
    out = tmp_path_factory.mktemp("eval") / "all.json"
    proc = run_script("evaluate.py", "--agent", "all", "--traffic", "heavy", "--episodes", "2", "--seed", "0",
                      "--workers", "1", "--json", out, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return out


def test_the_evaluation_report_has_the_summary_plots_and_the_paired_differences(evaluation, chromium, tmp_path):
    from merge_report.cli import main
    out, pngs = tmp_path / "eval.html", tmp_path / "pngs"
    assert main([str(evaluation), "-o", str(out), "--png-dir", str(pngs)]) == 0
    html = out.read_text()
    assert section_ids(html) == {"summary": "summary", "paired": "summary"}
    figs = embedded_pngs(html)
    assert set(figs) == {"summary-outcomes", "summary-distributions", "summary-rules", "paired-differences"}
    assert {p.stem for p in pngs.glob("*.png")} == set(figs)
    for agent in ("rl", "combined"):
        assert paired_row(evaluation, agent) in html, agent
    assert_not_blank(screenshot(chromium, out, tmp_path, height=1800))


def test_pooled_files_and_a_missing_baseline(evaluation, tmp_path):
    from merge_report.cli import main
    docs = json.loads(evaluation.read_text())
    (tmp_path / "st.json").write_text(json.dumps(docs[1]))          # one object, as evaluate --agent st writes
    (tmp_path / "rest.json").write_text(json.dumps([docs[0], docs[2]]))
    out = tmp_path / "pooled.html"
    assert main([str(tmp_path / "st.json"), str(tmp_path / "rest.json"), "-o", str(out)]) == 0
    html = out.read_text()
    assert all(paired_row(evaluation, agent) in html for agent in ("rl", "combined"))   # paired across the files
    assert main([str(evaluation), "-o", str(out), "--baseline", "nobody"]) == 0
    assert "No paired differences: no &#x27;nobody&#x27; agent in the results" in out.read_text()


# ------------------------------------------------------------------------------------------------- errors
def test_bad_inputs_end_with_exit_code_2_and_name_the_problem(chain_recording, evaluation, tmp_path,  # noqa: F811
                                                              capsys):
    from merge_recorder.mcap_io import load_recording, write_recording
    from merge_report.cli import main
    data = chain_recording["path"].read_bytes()
    (tmp_path / "truncated.mcap").write_bytes(data[: len(data) // 2])
    rec = load_recording(chain_recording["path"])
    rec.messages = [m for m in rec.messages if m.topic != "/merge/world_state"]
    write_recording(rec, tmp_path / "no_world.mcap")
    (tmp_path / "broken.json").write_text('{"agent": "st", "per_episode": [')
    (tmp_path / "other.json").write_text('{"episodes": []}')
    doc = json.loads(evaluation.read_text())[0]
    del doc["per_episode"][1]["outcome"]
    (tmp_path / "row.json").write_text(json.dumps(doc))
    (tmp_path / "notes.txt").write_text("not a report input")
    cases = {
        "missing.mcap": "missing.mcap: no such file",
        "truncated.mcap": "truncated.mcap: the recording is truncated or corrupt",
        "no_world.mcap": "no_world.mcap: no /merge/world_state messages",
        "broken.json": "broken.json: not valid JSON",
        "other.json": "other.json: not an evaluate result (keys episodes)",
        "row.json": "row.json agent 'rl': per_episode[1] has no 'outcome'",
        "notes.txt": "notes.txt: neither an MCAP recording (no MCAP magic) nor valid JSON",
    }
    for name, message in cases.items():
        out = tmp_path / (name + ".html")
        assert main([str(tmp_path / name), "-o", str(out)]) == 2, name
        err = capsys.readouterr().err
        assert message in err, (name, err)
        assert not out.exists(), name
    with pytest.raises(SystemExit) as exc:
        main([str(chain_recording["path"]), str(evaluation)])
    assert exc.value.code == 2 and "give one recording, or one or more evaluate --json files" in \
        capsys.readouterr().err
    # the command as scripts/report.py runs it, in a process of its own
    proc = run_script("report.py", tmp_path / "truncated.mcap", timeout=60)
    assert proc.returncode == 2 and "truncated.mcap: the recording is truncated or corrupt" in proc.stderr, proc.stderr
