"""The HTML report of a golden-test run: ``index.html`` with obtained, expected and diff
side by side for every failure (the table layout of apitrace's ``diff-images`` summary,
ecosystem.md §1), then a list of everything else that ran."""
from __future__ import annotations

import html
import os
from typing import Iterable

_STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.3em; } h2 { font-size: 1.1em; margin-top: 2em; }
table { border-collapse: collapse; }
td, th { border: 1px solid #ccc; padding: 4px 8px; vertical-align: top; text-align: left; }
.fail, .error { color: #b00; font-weight: bold; } .pass, .updated { color: #070; }
.skip, .xfail { color: #777; } .xpass { color: #a60; font-weight: bold; }
figure { display: inline-block; margin: 0 12px 0 0; text-align: center; }
figure img { width: 256px; image-rendering: pixelated; border: 1px solid #888;
  background: repeating-conic-gradient(#ddd 0% 25%, #fff 0% 50%) 50% / 16px 16px; }
pre { white-space: pre-wrap; font-size: 0.85em; margin: 4px 0; }
.failure { border-top: 2px solid #b00; padding: 8px 0 16px 0; }
"""

# Files a failure folder may hold; only folders made of these are pruned.
_OWN_FILES = {"obtained.png", "expected.png", "diff.png"}


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def write_report(out_dir: str, outcomes: Iterable, summary: str,
                 title: str = "tracevm test report") -> str:
    """Write ``out_dir/index.html``; returns its path. ``outcomes`` are
    :class:`tracevm.tools.golden.Outcome` (failures need ``report_dir`` set by
    :func:`tracevm.tools.golden.write_failure_images`)."""
    outcomes = list(outcomes)
    os.makedirs(out_dir, exist_ok=True)
    failures = [o for o in outcomes if o.status in ("fail", "error")]
    others = [o for o in outcomes if o.status not in ("fail", "error")]
    parts = [
        "<!DOCTYPE html>", "<html><head><meta charset=\"utf-8\">",
        f"<title>{_e(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{_e(title)}</h1>", f"<p>{_e(summary)}</p>",
    ]
    if failures:
        parts.append(f"<h2>Failures ({len(failures)})</h2>")
    for o in failures:
        parts.append(_failure_block(out_dir, o))
    imaged = [o for o in others if o.report_dir]
    if imaged:
        parts.append("<h2>Images kept (--keep-images)</h2>")
        for o in imaged:
            parts.append(_failure_block(out_dir, o))
    if outcomes:
        parts.append("<h2>All entries</h2><table><tr><th>entry</th><th>status</th>"
                     "<th>mode</th><th>details</th></tr>")
        for o in outcomes:
            parts.append(f"<tr><td>{_e(o.entry.name)}</td><td class=\"{_e(o.status)}\">"
                         f"{_e(o.status)}</td><td>{_e(o.entry.mode)}</td>"
                         f"<td>{_e(o.message)}</td></tr>")
        parts.append("</table>")
    parts.append("</body></html>")
    path = os.path.join(out_dir, "index.html")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")
    return path


def _failure_block(out_dir: str, o) -> str:
    e = o.entry
    rows = [f"<div class=\"failure\"><h3 class=\"{_e(o.status)}\">{_e(o.status.upper())}: "
            f"{_e(e.name)}</h3>",
            f"<pre>{_e(o.message)}</pre>"]
    if o.comparison is not None and not o.comparison.shape_mismatch and o.expected is not None:
        rows.append(f"<p>{_e(o.comparison.summary())}</p>")
    tol = {"exact": "exact sha256",
           "max_abs": f"max_abs limit {e.limit:g}, max_pixels {e.max_pixels}" if e.limit is not None else "max_abs",
           "rms": f"rms limit {e.limit:g}" if e.limit is not None else "rms"}.get(e.mode, e.mode)
    rows.append(f"<p>mode: {_e(tol)}; golden: <code>{_e(e.golden)}</code></p>")
    if o.report_dir:
        rel = os.path.relpath(o.report_dir, out_dir)
        figs = []
        for name, label in (("obtained.png", "obtained"), ("expected.png", "expected"),
                            ("diff.png", "diff")):
            if os.path.exists(os.path.join(o.report_dir, name)):
                src = f"{rel}/{name}".replace(os.sep, "/")
                figs.append(f"<figure><a href=\"{_e(src)}\"><img src=\"{_e(src)}\" "
                            f"alt=\"{label}\"></a><figcaption>{label}</figcaption></figure>")
            else:
                figs.append(f"<figure><figcaption>{label}: none</figcaption></figure>")
        rows.append("<div>" + "".join(figs) + "</div>")
    rows.append("</div>")
    return "\n".join(rows)


def prune_stale(out_dir: str, keep: set) -> None:
    """Remove failure folders of earlier runs (only folders made of our own image files,
    so nothing a user put there is touched)."""
    if not os.path.isdir(out_dir):
        return
    for n in os.listdir(out_dir):
        p = os.path.join(out_dir, n)
        if n in keep or not os.path.isdir(p):
            continue
        files = set(os.listdir(p))
        if files and files <= _OWN_FILES:
            for f in files:
                os.remove(os.path.join(p, f))
            os.rmdir(p)
