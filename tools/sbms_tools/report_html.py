"""A small markdown-to-HTML renderer for the validation report (no third-party package).

It handles what report.md uses: ATX headings, paragraphs, pipe tables, image lines,
fenced code blocks, '- ' lists, and the inline forms `code`, **bold** and [text](url).
"""

import html
import re

STYLE = """body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:.9em}
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:left}th{background:#eee}
img{max-width:100%;display:block;margin:1em 0}code{background:#f3f3f3;padding:0 .2em}
pre{background:#f3f3f3;padding:.6em;overflow-x:auto}"""


def inline(text):
    """Inline markdown of one line of text to HTML (escaped)."""
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for part in parts:
        if len(part) >= 2 and part.startswith("`") and part.endswith("`"):
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        s = html.escape(part)
        s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
        s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", r'<a href="\2">\1</a>', s)
        out.append(s)
    return "".join(out)


def _cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def render(md, title):
    """The whole document as an HTML page."""
    lines = md.splitlines()
    body, para = [], []

    def flush():
        if para:
            body.append("<p>" + inline(" ".join(para)) + "</p>")
            para.clear()

    i = 0
    while i < len(lines):
        line = lines[i]
        img = re.fullmatch(r"!\[([^\]]*)\]\(([^)]+)\)", line.strip())
        if not line.strip():
            flush()
        elif line.startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body.append("<pre>" + html.escape("\n".join(lines[i + 1:j])) + "</pre>")
            i = j
        elif m := re.match(r"(#{1,6}) (.*)", line):
            flush()
            level = len(m.group(1))
            body.append(f"<h{level}>{inline(m.group(2))}</h{level}>")
        elif img:
            flush()
            body.append(f'<img alt="{html.escape(img.group(1))}" '
                        f'src="{html.escape(img.group(2))}">')
        elif line.startswith("|"):
            flush()
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            rows = [_cells(r) for r in lines[i:j]]
            head = rows[0]
            data = [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
            t = ["<table><tr>" + "".join(f"<th>{inline(c)}</th>" for c in head) + "</tr>"]
            t += ["<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in data]
            body.append("".join(t) + "</table>")
            i = j - 1
        elif line.startswith("- "):
            flush()
            j = i
            items = []
            while j < len(lines) and lines[j].startswith(("- ", "  ")):
                if lines[j].startswith("- "):
                    items.append(lines[j][2:])
                else:
                    items[-1] += " " + lines[j].strip()
                j += 1
            body.append("<ul>" + "".join(f"<li>{inline(it)}</li>" for it in items) + "</ul>")
            i = j - 1
        else:
            para.append(line.strip())
        i += 1
    flush()
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}"
            f"</title><style>{STYLE}</style></head><body>\n" + "\n".join(body)
            + "\n</body></html>\n")
