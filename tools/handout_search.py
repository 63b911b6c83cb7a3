"""Offline full-text search across the handout pages (issue 22, item 4).

At build time each written page is cut at its headings into sections (page, heading,
anchor, plain text: prose, code, printed outputs and the math as its MathML text), and
``search-index.js`` beside the pages holds them all as one JavaScript assignment (a
``<script src>``, which a browser loads from ``file://``, where ``fetch`` of a JSON file is
refused). Each page's search box (:data:`SEARCH_HTML`, script :data:`SEARCH_JS`) finds
the sections holding every word typed, in either edition, and links to them. No network.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

INDEX_FILE = "search-index.js"
MAX_SECTION_CHARS = 6000  # of one section's text in the index (the page has the rest)
HEADING = re.compile(r'<h([23]) id="([^"]+)">(.*?)</h\1>', re.S)
DROP = re.compile(
    r"<(script|style|svg|nav)\b.*?</\1>"
    r'|<div class="(?:handout-player-controls|jp-InputPrompt|jp-OutputPrompt)[^"]*"[^>]*>.*?</div>',
    re.S,
)


def _plain(fragment: str) -> str:
    text = re.sub(r"<[^>]+>", " ", DROP.sub(" ", fragment))
    return " ".join(html.unescape(text).replace("¶", " ").split())


def sections(page_html: str, page: str, title: str, edition: str) -> list[dict]:
    """The sections of one finished page: ``{"p": file, "e": edition, "t": page title,
    "h": heading, "a": anchor, "x": text}``; the text before the first heading is the
    page's own entry (anchor "")."""
    body = re.split(r"<body\b[^>]*>", page_html, maxsplit=1)[-1]
    marks = list(HEADING.finditer(body))
    cuts = [(0, "", title)] + [(m.start(), m.group(2), _plain(m.group(3))) for m in marks]
    out = []
    for k, (start, anchor, heading) in enumerate(cuts):
        end = cuts[k + 1][0] if k + 1 < len(cuts) else len(body)
        text = _plain(body[start:end])
        if text:
            out.append(
                {
                    "p": page,
                    "e": edition,
                    "t": title,
                    "h": heading,
                    "a": anchor,
                    "x": text[:MAX_SECTION_CHARS],
                }
            )
    return out


def write_index(out: Path, entries: list[dict]) -> Path:
    """``search-index.js`` in ``out``: ``window.HANDOUT_SEARCH = [...]``."""
    target = out / INDEX_FILE
    blob = json.dumps(entries, ensure_ascii=False, separators=(",", ":")).replace("</", "<\\/")
    target.write_text(f"window.HANDOUT_SEARCH = {blob};\n", encoding="utf-8")
    return target


SEARCH_HTML = (
    '<form class="handout-search" role="search" onsubmit="return false">'
    '<input type="search" placeholder="Search all handouts" aria-label="Search all handouts" '
    'autocomplete="off"><ol class="handout-search-results" hidden></ol></form>'
)

SEARCH_JS = f"""<script src="{INDEX_FILE}"></script>
<script>
/* Offline search (tools.handout_search): every word typed must be in a section. */
(function () {{
  var form = document.querySelector(".handout-search");
  if (!form) return;
  var input = form.querySelector("input"), list = form.querySelector("ol");
  function esc(s) {{
    return s.replace(/[&<>"]/g, function (c) {{
      return {{"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}}[c]; }});
  }}
  function run() {{
    var words = input.value.toLowerCase().split(/\\s+/).filter(Boolean);
    var index = window.HANDOUT_SEARCH || [];
    list.innerHTML = "";
    if (!words.length) {{ list.hidden = true; return; }}
    var hits = index.filter(function (s) {{
      var t = (s.h + " " + s.x).toLowerCase();
      return words.every(function (w) {{ return t.indexOf(w) >= 0; }});
    }});
    hits.slice(0, 30).forEach(function (s) {{
      var t = s.x.toLowerCase(), at = Math.max(0, t.indexOf(words[0]) - 40);
      var li = document.createElement("li");
      li.innerHTML = '<a href="' + esc(s.p + (s.a ? "#" + s.a : "")) + '">' + esc(s.t) +
        (s.h && s.h !== s.t ? " &rsaquo; " + esc(s.h) : "") + " <small>(" + esc(s.e) +
        ")</small></a><span>" + esc((at ? "…" : "") + s.x.slice(at, at + 140)) + "…</span>";
      list.appendChild(li);
    }});
    if (!hits.length) list.innerHTML = "<li>No section holds every word.</li>";
    else if (hits.length > 30) {{
      var more = document.createElement("li");
      more.textContent = (hits.length - 30) + " more: add a word";
      list.appendChild(more);
    }}
    list.hidden = false;
  }}
  input.addEventListener("input", run);
  input.addEventListener("keydown", function (e) {{
    if (e.key === "Escape") {{ input.value = ""; run(); }}
  }});
}})();
</script>"""

SEARCH_CSS = """
 .handout-search { position: relative; margin: 0; }
 .handout-search input { font: 14px sans-serif; padding: 3px 6px; width: 14em;
                         max-width: 60vw; border: 1px solid #b8c4d0; border-radius: 4px; }
 .handout-search-results { position: absolute; right: 0; top: 100%; z-index: 10;
     width: min(34em, 92vw); max-height: 70vh; overflow-y: auto; margin: 4px 0 0;
     padding: 4px 0; list-style: none; background: #fff; border: 1px solid #c8d3de;
     border-radius: 4px; box-shadow: 0 2px 8px rgba(0,0,0,.15); font: 13px/1.4 sans-serif; }
 .handout-search-results li { padding: 4px 10px; border-bottom: 1px solid #eef1f4; }
 .handout-search-results li a { display: block; font-weight: bold; }
 .handout-search-results li span { color: #444; overflow-wrap: anywhere; }
 @media print { .handout-search { display: none !important; } }
"""
