"""The report as one self-contained HTML page: inline CSS, figures embedded as PNG at 200 dpi
(data: URLs), no script, prints on A4."""

from __future__ import annotations

import base64
import html
import io

import matplotlib.pyplot as plt

from dynamics.plots import DPI

from .model import Report

__all__ = ["to_html", "png_bytes"]

_CSS = """
body{font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;color:#1b1f24;
margin:0 auto;max-width:60rem;padding:1.5rem}
h1{font-size:1.6rem;margin:0 0 .2rem}h2{font-size:1.2rem;margin:1.6rem 0 .4rem;
border-bottom:1px solid #d0d7de;padding-bottom:.2rem}
.sub{color:#57606a;margin:0 0 1rem}table{border-collapse:collapse;margin:.6rem 0;width:100%}
caption{text-align:left;font-weight:600;padding:.2rem 0}th,td{border:1px solid #d0d7de;
padding:.25rem .5rem;text-align:left;vertical-align:top}th{background:#f6f8fa}
td.num{font-variant-numeric:tabular-nums}.meta td:first-child{width:9rem;color:#57606a}
.warn{background:#fff4e5;border-left:4px solid #d9480f;padding:.5rem .8rem;margin:.5rem 0}
figure{margin:1rem 0;break-inside:avoid}figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{color:#57606a;font-size:.9rem}
@media print{body{max-width:none;padding:0}h2{break-after:avoid}table{break-inside:avoid}}
"""


def png_bytes(fig) -> bytes:
    """A matplotlib Figure as PNG at :data:`dynamics.plots.DPI` (closed afterwards)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def _table(t) -> str:
    head = "".join(f"<th scope='col'>{html.escape(c)}</th>" for c in t.columns)
    rows = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in t.rows
    )
    return (
        f"<table><caption>{html.escape(t.caption)}</caption><thead><tr>{head}</tr></thead>"
        f"<tbody>{rows}</tbody></table>"
    )


def to_html(report: Report) -> str:
    """The page (UTF-8 text)."""
    e = html.escape
    out = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{e(report.title)}: {e(report.subtitle)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{e(report.title)}</h1><p class='sub'>{e(report.subtitle)}</p>",
        "<table class='meta'><tbody>"
        + "".join(f"<tr><td>{e(k)}</td><td>{e(v)}</td></tr>" for k, v in report.meta)
        + "</tbody></table>",
    ]
    n = 0
    for s in report.sections:
        out.append(f"<section><h2>{e(s.title)}</h2>")
        out += [
            f"<p class='warn' role='note'><strong>Warning:</strong> {e(w)}</p>" for w in s.warnings
        ]
        out += [f"<p>{e(p)}</p>" for p in s.paragraphs if p]
        if s.bullets:
            out.append("<ul>" + "".join(f"<li>{e(b)}</li>" for b in s.bullets) + "</ul>")
        out += [_table(t) for t in s.tables]
        for f in s.figures:
            n += 1
            data = base64.b64encode(png_bytes(f.make())).decode("ascii")
            out.append(
                f"<figure><img src='data:image/png;base64,{data}' alt='{e(f.title)}'>"
                f"<figcaption>Figure {n}. {e(f.title)}</figcaption></figure>"
            )
        out.append("</section>")
    out.append("</body></html>")
    return "\n".join(out)
