"""The report as one HTML file: sections of tables, notes and figures, the figures' PNGs embedded as base64 data
URIs (no file beside it is needed to read it). Text is escaped here and nowhere else."""
from __future__ import annotations

import base64
import math
from dataclasses import dataclass, field
from html import escape

STYLE = """
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 24px auto; max-width: 1000px; color: #222; }
h1 { font-size: 22px; } h2 { font-size: 18px; border-bottom: 1px solid #ccc; padding-bottom: 4px; margin-top: 36px; }
table { border-collapse: collapse; margin: 8px 0 16px; font-size: 13px; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
figure { margin: 12px 0 20px; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 13px; color: #444; margin-top: 4px; }
table.info td { text-align: left; }
p.note { font-size: 13px; color: #555; } nav a { margin-right: 10px; font-size: 13px; }
"""


@dataclass(frozen=True)
class Figure:
    name: str        # file stem when the PNGs are written beside the report (summary-outcomes, episode-1-st, ...)
    caption: str
    png: bytes


@dataclass
class Section:
    id: str          # the HTML id (the table of contents links to it)
    title: str
    css_class: str   # "summary" or "episode": what the section is, for readers and tests of the DOM
    blocks: list = field(default_factory=list)   # Figure, Table, or Note, in order

    def figures(self) -> list[Figure]:
        return [b for b in self.blocks if isinstance(b, Figure)]


@dataclass(frozen=True)
class Table:
    header: list[str]
    rows: list[list]


@dataclass(frozen=True)
class Note:
    text: str


def cell(value) -> str:
    """A table cell: floats to 3 significant decimals, NaN as '-', None as ''."""
    if value is None:
        return ""
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return f"{value:.3f}"
    return escape(str(value))


def _block(b) -> str:
    if isinstance(b, Figure):
        data = base64.b64encode(b.png).decode("ascii")
        return (f'<figure id="fig-{escape(b.name)}"><img alt="{escape(b.caption)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{escape(b.caption)}</figcaption></figure>")
    if isinstance(b, Table):
        head = "".join(f"<th>{escape(h)}</th>" for h in b.header)
        body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in row) + "</tr>" for row in b.rows)
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    if isinstance(b, Note):
        return f'<p class="note">{escape(b.text)}</p>'
    raise TypeError(f"not a report block: {b!r}")


def document(title: str, info: list[tuple[str, str]], sections: list[Section]) -> str:
    nav = "".join(f'<a href="#{escape(s.id)}">{escape(s.title)}</a>' for s in sections)
    info_rows = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in info)
    body = "".join(f'<section id="{escape(s.id)}" class="{escape(s.css_class)}"><h2>{escape(s.title)}</h2>'
                   + "".join(_block(b) for b in s.blocks) + "</section>" for s in sections)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{escape(title)}</h1><table class=\"info\">{info_rows}</table><nav>{nav}</nav>{body}"
            "</body></html>\n")
