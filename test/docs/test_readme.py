"""The README and docs/ as documents: copies of generated tables match their source, every relative link resolves,
the README stays a short user's document, and no file of the repository speaks of how it was developed or points
outside the checkout. Plain file checks: no ROS, no simulator."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
THIS = Path(__file__).resolve()

README_LIMIT_BYTES = 12_000   # about 10 KB of prose and the results table; detail lives in docs/

# (file holding the copy, opening marker, closing marker, generated source, kind)
# kind "rows": every table row of the copy is in the source, each group of rows (a row naming its first cell and the
#   "| |" rows after it) as consecutive lines of the source;
# kind "tables": the copy holds the source's tables whole: the same table rows in the same order, and the source's
#   prose lines verbatim.
COPIES = [
    ("README.md", "<!-- copy of docs/paper_tables.md: summary -->", "<!-- end copy -->", "docs/paper_tables.md", "rows"),
    ("docs/results.md", "<!-- paper-tables -->", "<!-- end paper-tables -->", "docs/paper_tables.md", "tables"),
]

SKIP_SUFFIXES = (".mcap", ".onnx", ".pt", ".zip", ".png")
# the patterns are spelled in parts, so that a grep of the repository for these words does not find the checker
SHARED, SESSION = "../" + "shared", "sess" + "ion"
FORBIDDEN = [
    (re.compile(re.escape(SHARED)), "a path outside the checkout"),
    (re.compile(rf"\bthis {SESSION}\b", re.IGNORECASE), "development history ('this ...')"),
    (re.compile(r"steps_this_session"), "development history (steps_this_session)"),
    (re.compile(r"\bsession (?:[1-9][0-9]?)\b", re.IGNORECASE), "development history ('session N')"),
]


# ---------------------------------------------------------------------------------------------------------------
# copies of generated tables

def block(text: str, start: str, end: str) -> list[str]:
    """The lines between the two markers (each must occur exactly once, in that order)."""
    assert text.count(start) == 1, f"marker {start!r} must occur once, found {text.count(start)}"
    assert text.count(end) == 1, f"marker {end!r} must occur once, found {text.count(end)}"
    head, rest = text.split(start, 1)
    inner, _ = rest.split(end, 1)
    return inner.strip("\n").splitlines()


def table_rows(lines: list[str]) -> list[str]:
    return [ln for ln in lines if ln.startswith("|")]


def row_groups(rows: list[str]) -> list[list[str]]:
    """Rows split where a row names its first cell: a group is that row and the continuation rows ("| | ...")."""
    groups: list[list[str]] = []
    for row in rows:
        first = row.split("|")[1].strip() if row.count("|") >= 2 else ""
        if first or not groups:
            groups.append([row])
        else:
            groups[-1].append(row)
    return groups


def contains_run(haystack: list[str], run: list[str]) -> bool:
    n = len(run)
    return any(haystack[i:i + n] == run for i in range(len(haystack) - n + 1))


def copy_problems(copy_lines: list[str], source_text: str, kind: str) -> list[str]:
    """What makes the copy differ from its source (empty: it is a faithful copy)."""
    src_lines = source_text.splitlines()
    rows = table_rows(copy_lines)
    if not rows:
        return ["the copy holds no table rows"]
    problems = []
    if kind == "rows":
        for group in row_groups(rows):
            if not contains_run(src_lines, group):
                missing = [r for r in group if r not in src_lines]
                problems.append(f"not in the source as consecutive lines: {missing or group}")
    elif kind == "tables":
        if rows != table_rows(src_lines):
            src_rows = table_rows(src_lines)
            diff = [f"copy {a!r} != source {b!r}" for a, b in zip(rows, src_rows) if a != b]
            problems.append(f"table rows differ ({len(rows)} in the copy, {len(src_rows)} in the source): "
                            + "; ".join(diff[:3]))
        for ln in src_lines:
            if ln.strip() and not ln.startswith(("|", "#")) and ln not in copy_lines:
                problems.append(f"source line missing from the copy: {ln[:80]!r}")
    else:
        raise ValueError(kind)
    return problems


@pytest.mark.parametrize("holder,start,end,source,kind", COPIES, ids=[c[0] for c in COPIES])
def test_copy_matches_its_source(holder, start, end, source, kind):
    copy_lines = block((ROOT / holder).read_text(), start, end)
    problems = copy_problems(copy_lines, (ROOT / source).read_text(), kind)
    assert not problems, f"{holder}: the copy of {source} differs (regenerate the copy from it):\n" + \
        "\n".join(problems)


def test_readme_copy_holds_every_in_distribution_model():
    rows = table_rows(block(README.read_text(), COPIES[0][1], COPIES[0][2]))
    named = [g[0].split("|")[1].strip() for g in row_groups(rows)]
    for model in ("heavy", "medium", "low", "moderate", "fast"):
        assert model in named, f"README's results table lacks {model}"


@pytest.mark.parametrize("kind", ["rows", "tables"])
def test_an_altered_copy_fails(kind):
    """The check is not vacuous: a changed figure, a row moved to another model, an emptied copy all fail it."""
    holder, start, end, source, _ = next(c for c in COPIES if c[4] == kind)
    copy_lines = block((ROOT / holder).read_text(), start, end)
    src = (ROOT / source).read_text()
    assert not copy_problems(copy_lines, src, kind)
    data = [i for i, ln in enumerate(copy_lines) if ln.startswith("|") and re.search(r"\d\.\d", ln)]
    assert data, "no data rows to alter"

    altered = list(copy_lines)
    i = data[0]
    altered[i] = re.sub(r"(\d)\.(\d)", lambda m: f"{(int(m.group(1)) + 1) % 10}.{m.group(2)}", altered[i], count=1)
    assert altered[i] != copy_lines[i]
    assert copy_problems(altered, src, kind), "a changed figure went unnoticed"

    cont = [i for i in data if copy_lines[i].startswith("| |")]
    if len(cont) >= 4:   # swap a continuation row of the first group with the matching one of a later group
        a = cont[0]
        b = next(j for j in cont if j > a + 2 and copy_lines[j].split("|")[2] == copy_lines[a].split("|")[2]
                 and copy_lines[j] != copy_lines[a])
        moved = list(copy_lines)
        moved[a], moved[b] = moved[b], moved[a]
        assert copy_problems(moved, src, kind), "a row moved to another traffic model went unnoticed"

    assert copy_problems([ln for ln in copy_lines if not ln.startswith("|")], src, kind)


# ---------------------------------------------------------------------------------------------------------------
# links

FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.MULTILINE | re.DOTALL)
CODE_SPAN = re.compile(r"`[^`\n]*`")
INLINE_LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.MULTILINE)
HTML_SRC = re.compile(r"<(?:img|a)\b[^>]*\b(?:src|href)=\"([^\"]+)\"", re.IGNORECASE)
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def link_targets(text: str) -> list[str]:
    """Targets of inline links and images, reference definitions and HTML src/href, outside code (a code span in a
    link's text, [`x`](y), leaves the link: [](y))."""
    prose = CODE_SPAN.sub("", FENCE.sub("", text))
    return [m.group(1) for rx in (INLINE_LINK, REF_DEF, HTML_SRC) for m in rx.finditer(prose)]


def markdown_files() -> list[Path]:
    return [README] + sorted(DOCS.glob("*.md"))


@pytest.mark.parametrize("md", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(md):
    bad = []
    for target in link_targets(md.read_text()):
        if SCHEME.match(target) or target.startswith("#"):
            continue   # http(s), mailto: not files; an anchor of the page itself
        path = target.split("#", 1)[0].split("?", 1)[0]
        if not path:
            continue
        if path.startswith("/"):
            bad.append(f"{target}: an absolute path")
            continue
        resolved = (md.parent / path).resolve()
        try:
            resolved.relative_to(ROOT)
        except ValueError:
            bad.append(f"{target}: outside the repository")
            continue
        if not resolved.exists():
            bad.append(f"{target}: no such file")
    assert not bad, f"{md.relative_to(ROOT)}: links that do not resolve:\n" + "\n".join(bad)


def test_link_finder_sees_links():
    text = "a [x](docs/a.md) and ![img](b.png \"t\") and [`c`](c.md#s)\n```\n[not](in_code.md)\n```\n[r]: ref.md\n"
    assert link_targets(text) == ["docs/a.md", "b.png", "c.md#s", "ref.md"]


# ---------------------------------------------------------------------------------------------------------------
# the README's size

def test_readme_is_short():
    size = README.stat().st_size
    assert size < README_LIMIT_BYTES, f"README.md is {size} bytes; the user's document stays under " \
        f"{README_LIMIT_BYTES} (move detail into docs/)"


def test_readme_links_every_docs_page():
    linked = {(ROOT / t.split("#", 1)[0]).resolve() for t in link_targets(README.read_text()) if not SCHEME.match(t)}
    unlinked = [p.name for p in sorted(DOCS.glob("*.md")) if p.resolve() not in linked]
    assert not unlinked, f"README.md links no page {unlinked}"


def test_readme_opens_with_the_two_commands():
    text = README.read_text()
    fence = text.index("```bash")
    assert not re.search(r"^## ", text[:fence], re.MULTILINE), "the two commands come before any section"
    first_block = text[fence:text.index("```", fence + 3)]
    assert "scripts/run.sh" in first_block and "scripts/test.sh" in first_block


# ---------------------------------------------------------------------------------------------------------------
# no development history, nothing outside the checkout

def repository_files() -> list[Path]:
    """The files git tracks, and the new ones it would track (untracked, not ignored)."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = []
    for name in sorted(set(out.decode().split("\0")) - {""}):
        p = ROOT / name
        if p.is_symlink() or not p.is_file() or p.resolve() == THIS or p.suffix.lower() in SKIP_SUFFIXES:
            continue
        files.append(p)
    return files


def text_of(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None   # binary
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def test_no_development_history_or_outside_paths():
    hits = []
    for path in repository_files():
        text = text_of(path)
        if text is None:
            continue
        for pattern, why in FORBIDDEN:
            for m in pattern.finditer(text):
                line = text.count("\n", 0, m.start()) + 1
                hits.append(f"{path.relative_to(ROOT)}:{line}: {why}: {m.group(0)!r}")
    assert not hits, "tell the product, not its development; point at nothing outside the repository:\n" + \
        "\n".join(hits[:50])


def test_forbidden_patterns_match():
    samples = {f"see {SHARED}/x": 0, f"as in this {SESSION}": 1, f"steps_this_{SESSION}": 2, f"done in {SESSION} 9": 3}
    for text, k in samples.items():
        assert FORBIDDEN[k][0].search(text), text
    for clean in (f"a {SESSION} of 10 min", "steps_this_run", f"{SESSION} 100ms", "shared/ inside the repo"):
        assert not any(p.search(clean) for p, _ in FORBIDDEN), clean
