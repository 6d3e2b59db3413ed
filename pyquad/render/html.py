"""One self-contained web page from data: a ``Page`` of sections, each a list of blocks
(text, bullet items, sortable tables, images, video clips), rendered into one HTML file
with everything embedded - styles, the table-sorting script, figures and clips as
``data:`` URIs - so it opens from disk with no server and no network. The same renderer
serves ``reproduce``'s ``index.html`` and any later report; it knows no study.

A table sorts by any column on a click of its header (again: the other way): cells that
start with a number sort by it, the others after them as text.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

from ..fileio import atomic_write_bytes
from ..safe_read import read_bytes
from .tables import Table

PathLike = Union[str, Path]


@dataclass(frozen=True)
class Text:
    """A paragraph of plain text (escaped)."""

    text: str


@dataclass(frozen=True)
class Items:
    """A bullet list of plain-text items."""

    items: tuple[str, ...]


@dataclass(frozen=True)
class SortableTable:
    """A table whose rows a reader sorts by clicking a column header."""

    caption: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    notes: tuple[str, ...] = ()

    @classmethod
    def of(cls, table: Table) -> SortableTable:
        """The page's form of a ``render.tables`` table (its formatted cells)."""
        return cls(table.caption, table.columns, table.rows, table.notes)


@dataclass(frozen=True)
class Image:
    """A figure embedded as bytes (PNG by default)."""

    data: bytes
    caption: str = ""
    mime: str = "image/png"


@dataclass(frozen=True)
class Video:
    """A clip embedded as bytes; ``duration`` (s) is what the player should report."""

    data: bytes
    caption: str = ""
    duration: float = 0.0
    mime: str = "video/mp4"


@dataclass(frozen=True)
class Gallery:
    """Images and videos side by side."""

    items: tuple[Image | Video, ...]


Block = Union[Text, Items, SortableTable, Image, Video, Gallery]


@dataclass(frozen=True)
class Section:
    title: str
    blocks: tuple[Block, ...] = ()


@dataclass(frozen=True)
class Page:
    """A title, the sections in order and a footer section (the provenance)."""

    title: str
    sections: tuple[Section, ...] = ()
    footer: Section | None = None
    subtitle: str = ""
    meta: dict[str, str] = field(default_factory=dict)


_NUMBER = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")

_STYLE = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1200px;
padding:1em 2em;color:#222;line-height:1.45}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
th:first-child,td:first-child{text-align:left}
th{background:#f3f3f3;cursor:pointer;user-select:none;white-space:nowrap}
th[data-order=asc]::after{content:' \\25B2'}th[data-order=desc]::after{content:' \\25BC'}
tr:nth-child(even) td{background:#fafafa}
.scroll{overflow-x:auto}.notes{font-size:.85em;color:#555}
.gallery{display:flex;flex-wrap:wrap;gap:1em}.gallery figure{width:min(100%,320px)}
figure{margin:.6em 0}figcaption{font-size:.85em;color:#444}
img{max-width:100%;height:auto}video{max-width:100%;background:#000}
footer{margin-top:2em;border-top:1px solid #ccc;font-size:.9em;color:#333}
"""

_SCRIPT = """
(function(){
  function key(td){
    var n=td.getAttribute('data-num');
    return n===null?[1,td.textContent.trim().toLowerCase()]:[0,parseFloat(n)];
  }
  function cmp(a,b){
    if(a[0]!==b[0])return a[0]-b[0];
    return a[1]<b[1]?-1:a[1]>b[1]?1:0;
  }
  document.querySelectorAll('table.sortable').forEach(function(table){
    var heads=table.tHead.rows[0].cells;
    Array.prototype.forEach.call(heads,function(th,col){
      th.addEventListener('click',function(){
        var asc=th.getAttribute('data-order')!=='asc';
        Array.prototype.forEach.call(heads,function(h){h.removeAttribute('data-order');});
        th.setAttribute('data-order',asc?'asc':'desc');
        var body=table.tBodies[0];
        var rows=Array.prototype.slice.call(body.rows);
        rows.sort(function(r,s){
          var c=cmp(key(r.cells[col]),key(s.cells[col]));return asc?c:-c;
        });
        rows.forEach(function(r){body.appendChild(r);});
      });
    });
  });
})();
"""


def _e(text: str) -> str:
    return html.escape(str(text), quote=True)


def _cell(text: str) -> str:
    m = _NUMBER.match(str(text))
    num = f' data-num="{_e(m.group(1))}"' if m else ""
    return f"<td{num}>{_e(text)}</td>"


def _table(t: SortableTable) -> str:
    head = "".join(f'<th scope="col">{_e(c)}</th>' for c in t.columns)
    body = "\n".join("<tr>" + "".join(_cell(c) for c in row) + "</tr>" for row in t.rows)
    notes = "".join(f'<p class="notes">{_e(n)}</p>' for n in t.notes)
    return (
        f'<div class="scroll"><table class="sortable"><caption>{_e(t.caption)}</caption>'
        f"<thead><tr>{head}</tr></thead><tbody>\n{body}\n</tbody></table></div>{notes}"
    )


def _data_uri(mime: str, data: bytes) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def _figure(item: Image | Video) -> str:
    cap = f"<figcaption>{_e(item.caption)}</figcaption>" if item.caption else ""
    if isinstance(item, Image):
        media = f'<img src="{_data_uri(item.mime, item.data)}" alt="{_e(item.caption)}">'
    else:
        media = (
            f'<video controls muted loop playsinline preload="auto" '
            f'data-duration="{item.duration:.6g}" src="{_data_uri(item.mime, item.data)}">'
            "</video>"
        )
    return f"<figure>{media}{cap}</figure>"


def _block(b: Block) -> str:
    if isinstance(b, Text):
        return f"<p>{_e(b.text)}</p>"
    if isinstance(b, Items):
        return "<ul>" + "".join(f"<li>{_e(i)}</li>" for i in b.items) + "</ul>"
    if isinstance(b, SortableTable):
        return _table(b)
    if isinstance(b, (Image, Video)):
        return _figure(b)
    if isinstance(b, Gallery):
        return '<div class="gallery">' + "".join(_figure(i) for i in b.items) + "</div>"
    raise TypeError(f"not a page block: {type(b).__name__}")


def _section(s: Section, tag: str = "section") -> str:
    inner = "\n".join(_block(b) for b in s.blocks)
    return f"<{tag}><h2>{_e(s.title)}</h2>\n{inner}\n</{tag}>"


def render_page(page: Page) -> str:
    """The page as one HTML document (UTF-8, no external resource)."""
    meta = "".join(f'<meta name="{_e(k)}" content="{_e(v)}">' for k, v in page.meta.items())
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        # nothing may be fetched: every resource is inline or a data: URI
        '<meta http-equiv="Content-Security-Policy" content="default-src \'none\'; '
        "img-src data:; media-src data:; style-src 'unsafe-inline'; "
        "script-src 'unsafe-inline'\">",
        meta,
        f"<title>{_e(page.title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_e(page.title)}</h1>",
        f"<p>{_e(page.subtitle)}</p>" if page.subtitle else "",
        *(_section(s) for s in page.sections),
        _section(page.footer, "footer") if page.footer else "",
        f"<script>{_SCRIPT}</script></body></html>",
    ]
    return "\n".join(p for p in parts if p) + "\n"


def write_page(page: Page, path: PathLike) -> Path:
    """Write ``render_page(page)`` to ``path`` whole or not at all; returns the path."""
    return atomic_write_bytes(Path(path), render_page(page).encode("utf-8"))


#: A figure embedded in a page is at most this large (the project's own PNGs are ~0.1 MB).
MAX_FIGURE_BYTES = 64 * 2**20


def images(paths: Sequence[Path], captions: Sequence[str]) -> tuple[Image, ...]:
    """Image blocks of the PNG files that exist among ``paths`` (read through safe_read)."""
    return tuple(
        Image(read_bytes(p, what="figure", max_bytes=MAX_FIGURE_BYTES), c)
        for p, c in zip(paths, captions)
        if p.is_file()
    )
