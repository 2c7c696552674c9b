"""One self-contained HTML page for a CI artifact: ``check --html FILE`` and ``figure8 --html FILE``.

The verdict first (large, green PASSED / red FAILED with its counts, inside the first screen),
then every failure with its numbers, the plots, the model's provenance (its README's provenance,
the model folder and the file hashes each solver read: :func:`comparison.provenance.inputs_used`)
and the rest of the report.  Self-contained so that it opens from a downloaded artifact with no
network: images are data: URIs, the CSS is inline, there is no script, and the page's own
Content-Security-Policy forbids loading anything else.  Every string from the report or the
model is escaped (``html.escape``).

Report fields are read generically (the failure dicts' keys, the counts, the K&C verdicts, any
top-level key of ``to_dict()`` this page does not know): a new verdict kind or summary entry
appears on the page without a change here.
"""

from __future__ import annotations

import base64
import hashlib
import html
import math
import re
import tempfile
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from .core.io import ensure_dir, write_text_atomic
from .core.model import SuspensionModel

_PROVENANCE_HEADING = re.compile(r"^## +(provenance\b|sources?$)", re.IGNORECASE)   # hand-written / generated READMEs
_SECTION = re.compile(r'<section id="([a-z0-9-]+)"><h2>(.*?)</h2>')

# What the page may load: its own inline CSS and data: images, nothing from anywhere.
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0; color: #1d1d1f; }
#verdict { padding: 18px 28px; color: #fff; }
#verdict.passed { background: #1a7f37; }
#verdict.failed { background: #cf222e; }
#verdict .word { font-size: 56px; font-weight: 800; letter-spacing: 2px; line-height: 1.1; }
#verdict .line { font-size: 19px; margin-top: 4px; }
#verdict .counts { font-size: 16px; margin-top: 6px; opacity: 0.95; }
#verdict .what { font-size: 14px; margin-top: 6px; opacity: 0.9; }
#verdict nav { font-size: 14px; margin-top: 6px; }
#verdict nav a { color: #fff; }
main { padding: 4px 28px 28px; }
h2 { margin: 22px 0 8px; font-size: 20px; border-bottom: 1px solid #d0d7de; }
h3 { margin: 14px 0 6px; font-size: 16px; }
.wide { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; margin: 6px 0 10px; font-size: 13px; }
th, td { border: 1px solid #d0d7de; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #f6f8fa; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr.failed td:first-child { border-left: 4px solid #cf222e; }
code, .hash { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 12px; word-break: break-all; }
figure { margin: 10px 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #d0d7de; }
figcaption, .note { color: #57606a; font-size: 13px; }
"""


# -- the two pages ---------------------------------------------------------------------------------


def check_page(report, model: SuspensionModel, models: dict[str, SuspensionModel] | None = None) -> str:
    """The page of a :class:`comparison.check_report.CheckReport` run on ``model`` (``models``: the
    solvers given another model folder, ``--compare-model``)."""
    d = report.to_dict()
    counts = d.get("counts", {})
    sections = [_failures_section(d.get("failures", []))]
    png, why = check_sweep_png(report, model)
    caption = (f"the check's vertical cases (equal vertical forces on both wheels, {why}) through every solver "
               "that answered them all")
    sections.append(_section("plots", "Plots", _figure(png, caption) if png else _note(f"no plot: {why}")))
    sections.append(_section("cases", "Cases", _cases_table(d.get("cases", []), d.get("solvers", []))))
    if d.get("kc"):
        sections.append(_section("kc", "K&amp;C figures", _value(d["kc"])))
    sections.append(_section("tolerances", "Tolerances", _value(d.get("tolerances", {}))))
    sections.append(_provenance_section(model, models, d.get("solvers", [])))
    sections.append(_others_section(d, known=("model", "passed", "failures", "cases", "solvers", "tolerances",
                                              "counts", "kc")))
    what = f"check · model {report.model} · solvers {', '.join(report.solvers)}" + (
        f" · {report.time_s:.1f} s" if report.time_s else "")
    return _page(f"check {report.model}: {'PASSED' if report.passed else 'FAILED'}", report.passed,
                 report.summary_line(), counts, what, sections)


def figure8_page(model: SuspensionModel, solvers, summary: dict, failures: list, verdict_line: str,
                 png: bytes, n_points: int, refused_points: int = 0) -> str:
    """The page of a ``figure8`` run: its verdict line, its failures (comparison.check_report.Failure),
    its summary dict (rendered generically), the PNG's bytes; ``refused_points``: how many points a
    solver refused (the run then fails, as its exit code does)."""
    passed = not failures and not refused_points
    counts = {"points": n_points, "solvers": len(solvers), "failures": len(failures),
              "failed points": len({f.case for f in failures})}
    if refused_points:
        counts["refused points"] = refused_points
    sections = [_failures_section([f.to_dict() for f in failures]),
                _section("plots", "Plots", _figure(png, f"the Figure 8 sweep, {n_points} points")),
                _section("summary", "Summary", _value(summary)),
                _provenance_section(model, None, list(solvers))]
    what = f"figure8 · model {model.name} · solvers {', '.join(solvers)}"
    return _page(f"figure8 {model.name}: {'PASSED' if passed else 'FAILED'}", passed, verdict_line, counts,
                 what, sections)


def write_page(path: str | Path, text: str) -> Path:
    """Write the page atomically (its folder created if needed); the path was checked before the
    work started (``check_output_file``)."""
    path = Path(path)
    ensure_dir(path.parent)
    return write_text_atomic(path, text)


# -- the check's plot --------------------------------------------------------------------------------


def check_sweep_png(report, model: SuspensionModel) -> tuple[bytes | None, str]:
    """The Figure 8 plot (:func:`comparison.plots.figure8_png`) at the check's vertical cases, from
    the results the check already has: (PNG bytes, what it shows) or (None, why there is none)."""
    from .crosscheck import SweepPoint
    from .plots import figure8_png

    vertical = [c for c in report.cases if c.case.group == "vertical"]
    solvers = [s for s in report.solvers if vertical and all(s in c.results for c in vertical)]
    if len(vertical) < 2:
        return None, f"{len(vertical)} vertical case(s) in the check, a curve needs 2"
    if not solvers:
        return None, "no solver answered every vertical case"
    points = [SweepPoint(np.asarray(c.case.left_n, float), np.asarray(c.case.right_n, float),
                         {s: c.results[s] for s in solvers}) for c in vertical]
    with tempfile.TemporaryDirectory(prefix="check-html-") as tmp:
        path = Path(tmp) / "sweep.png"
        figure8_png(points, solvers, path, model_name=report.model, design_z_g_mm=model.design_z_g_mm)
        return path.read_bytes(), f"{len(points)} points"


# -- provenance ------------------------------------------------------------------------------------


def model_provenance(model: SuspensionModel) -> dict[str, Any]:
    """What a reader needs to know where the numbers came from: the model's name, description and
    source, its folder and file hashes (:func:`comparison.provenance.inputs_used`) and its README's
    sha256."""
    from .provenance import inputs_used

    out = {"description": model.description, "source": model.source} | inputs_used(model, None)
    readme = Path(model.folder) / "README.md" if model.folder else None
    out["readme_sha256"] = hashlib.sha256(readme.read_bytes()).hexdigest() if readme and readme.is_file() else None
    return out


def readme_provenance(model: SuspensionModel) -> str | None:
    """The README's title, its opening paragraphs and its provenance/source sections (markdown)."""
    readme = Path(model.folder) / "README.md" if model.folder else None
    if not (readme and readme.is_file()):
        return None
    keep, out = True, []
    for line in readme.read_text(encoding="utf-8", errors="replace").splitlines():
        if line.startswith("## "):
            keep = _PROVENANCE_HEADING.match(line) is not None
        if keep:
            out.append(line)
    return "\n".join(out).strip() or None


def _provenance_section(model: SuspensionModel, models: dict | None, solvers: list[str]) -> str:
    given: dict[str, SuspensionModel] = {s: (models or {}).get(s, model) for s in solvers} or {"": model}
    groups: dict[int, list[str]] = {}
    for s, m in given.items():
        groups.setdefault(id(m), []).append(s)
    columns = {(", ".join(names) or "all solvers"): model_provenance(given[names[0]]) for names in groups.values()}
    keys = _union_keys(list(columns.values()))     # one row per item: the hashes are long, the columns few
    rows = [f"<th>{_e(k)}</th>" + "".join(f'<td class="hash">{_e(_fmt(c.get(k)))}</td>' if k.endswith("sha256")
                                          else _cell(c.get(k)) for c in columns.values()) for k in keys]
    body = "<h3>the model each solver read</h3>" + _table(_head(["", *columns]), rows)
    for m in {str(m.folder): m for m in given.values()}.values():     # a README once per folder
        text = readme_provenance(m)
        body += f"<h3>{_e(m.name)}: README.md</h3>" + (_markdown(text) if text else _note("the model folder has no README.md"))
    return _section("provenance", "Provenance", body)


def _markdown(text: str) -> str:
    """The few markdown forms a model README uses: headings, pipe tables, bullet lists (an item
    may go on over indented lines), paragraphs; every text escaped, inline markup left as written."""
    blocks: list[tuple[str, list[str]]] = []          # (kind, lines): h, table, ul, p

    for line in text.splitlines():
        s = line.strip()
        kind = blocks[-1][0] if blocks else None
        if not s:
            blocks.append(("", []))
        elif s.startswith("#"):
            blocks.append(("h", [s.lstrip("#").strip()]))
        elif s.startswith("|"):
            blocks.append(("table", [s])) if kind != "table" else blocks[-1][1].append(s)
        elif s.startswith(("* ", "- ")):
            blocks.append(("ul", [s[2:]])) if kind != "ul" else blocks[-1][1].append(s[2:])
        elif kind == "ul" and line[:1].isspace():
            blocks[-1][1][-1] += " " + s                 # an item's continuation line
        elif kind == "p":
            blocks[-1][1].append(s)
        else:
            blocks.append(("p", [s]))
    out = []
    for kind, lines in blocks:
        if kind == "h":
            out.append(f"<h4>{_e(lines[0])}</h4>")
        elif kind == "p":
            out.append(f"<p>{_e(' '.join(lines))}</p>")
        elif kind == "ul":
            out.append("<ul>" + "".join(f"<li>{_e(item)}</li>" for item in lines) + "</ul>")
        elif kind == "table":
            rows = [[c.strip() for c in r.strip("|").split("|")] for r in lines
                    if not set(r.replace("|", "").strip()) <= set("-: ")]      # not the |---| rule
            out.append(_table(_head(rows[0]), ["".join(f"<td>{_e(c)}</td>" for c in r) for r in rows[1:]]))
    return "\n".join(out)


# -- building blocks ---------------------------------------------------------------------------------


def _page(title: str, passed: bool, line: str, counts: dict, what: str, sections: list[str]) -> str:
    word, cls = ("PASSED", "passed") if passed else ("FAILED", "failed")
    counts_text = " · ".join(f"{_e(str(k).replace('_', ' '))}: {_e(_fmt(v))}" for k, v in counts.items())
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    return "\n".join([
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)}</title><style>{CSS}</style></head><body>",
        f'<header id="verdict" class="{cls}" data-passed="{str(passed).lower()}">',
        f'<div class="word">{word}</div><div class="line">{_e(line)}</div>',
        f'<div class="counts">{counts_text}</div><div class="what">{_e(what)} · written {stamp}</div>',
        f"<nav>{_nav(sections)}</nav></header><main>", *sections, "</main></body></html>", ""])


def _nav(sections: list[str]) -> str:
    """Links to the page's sections (a long failure list pushes the plot far down)."""
    found = [m.groups() for m in (_SECTION.match(x) for x in sections) if m]
    return " · ".join(f'<a href="#{ident}">{title}</a>' for ident, title in found)


def _section(ident: str, title: str, body: str) -> str:
    return f'<section id="{ident}"><h2>{title}</h2>\n{body}\n</section>'


def _failures_section(failures: list[dict]) -> str:
    if not failures:
        return _section("failures", "Failures (0)", _note("none"))
    keys = _union_keys(failures)
    rows = ["".join(_cell(f.get(k)) for k in keys) for f in failures]
    return _section("failures", f"Failures ({len(failures)})", _table(_head(keys), rows, row_class="failure"))


def _cases_table(cases: list[dict], solvers: list[str]) -> str:
    """One row per case: its loads, verdict, failure count, largest |dZ_G| and each solver's Z_G
    or error."""
    if not cases:
        return _note("no cases")
    head = ["case", "group", "verdict", "failures", "left_n", "right_n", "max |dZ_G| mm"] + [
        f"{s} Z_Gs, Z_Gd mm" for s in solvers]
    rows = []
    for c in cases:
        dz = [v for v in (c.get("max_abs_dz_mm") or {}).values() if v is not None]
        cells = [_cell(c.get("name")), _cell(c.get("group")), _cell("ok" if c.get("passed") else "FAILED"),
                 _cell(len(c.get("failures", []))), _cell(c.get("left_n")), _cell(c.get("right_n")),
                 _cell(max(dz) if dz else None)]
        for s in solvers:
            r = (c.get("results") or {}).get(s)
            if r is None:
                cells.append(_cell(None))
            elif "error" in r:
                cells.append(_cell(f"{r['error']}: {r.get('message', '')}"))
            else:
                cells.append(_cell(f"{_fmt(r.get('z_gs_mm'))}, {_fmt(r.get('z_gd_mm'))}"))
        rows.append(("" if c.get("passed") else "failed", "".join(cells)))
    return _table(_head(head), [r for _, r in rows], row_class=[cls for cls, _ in rows])


def _others_section(d: dict, known: tuple[str, ...]) -> str:
    rest = {k: v for k, v in d.items() if k not in known}
    return _section("more", "More of the report", _value(rest)) if rest else ""


def _table(head: str, rows: list[str], row_class: str | list[str] = "") -> str:
    """A table (``head``: its header row's cells, ``rows``: each row's cells) in a box that scrolls
    sideways by itself, so that a wide table never widens the page."""
    classes = row_class if isinstance(row_class, list) else [row_class] * len(rows)
    body = "".join(f'<tr class="{c}">{r}</tr>' if c else f"<tr>{r}</tr>" for c, r in zip(classes, rows))
    return f'<div class="wide"><table>{f"<tr>{head}</tr>" if head else ""}{body}</table></div>'


def _head(names: list[str]) -> str:
    return "".join(f"<th>{_e(n)}</th>" for n in names)


def _figure(png: bytes, caption: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{_e(caption)}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _note(text: str) -> str:
    return f'<p class="note">{_e(text)}</p>'


def _value(v: Any) -> str:
    """Any JSON-like value as HTML: dicts and lists of dicts as tables, scalars as text."""
    if isinstance(v, dict):
        if not v:
            return _note("none")
        if all(isinstance(x, dict) and all(_scalar(y) for y in x.values()) for x in v.values()):
            keys = _union_keys(list(v.values()))
            return _table(_head(["", *keys]),
                          [f"<th>{_e(k)}</th>" + "".join(_cell(x.get(c)) for c in keys) for k, x in v.items()])
        return _table("", [f"<th>{_e(k)}</th><td>{_inner(x)}</td>" for k, x in v.items()])
    if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
        keys = _union_keys(v)
        return _table(_head(keys), ["".join(_cell(x.get(k)) for k in keys) for x in v])
    return _e(_fmt(v))


def _inner(v: Any) -> str:
    return _value(v) if isinstance(v, dict | list) and not _scalar_list(v) else _e(_fmt(v))


def _cell(v: Any) -> str:
    num = isinstance(v, int | float | np.floating | np.integer) and not isinstance(v, bool)
    return f'<td class="num">{_e(_fmt(v))}</td>' if num else f"<td>{_inner(v)}</td>"


def _scalar(v: Any) -> bool:
    return v is None or isinstance(v, str | int | float | bool | np.floating | np.integer) or _scalar_list(v)


def _scalar_list(v: Any) -> bool:
    return isinstance(v, list | tuple) and all(x is None or isinstance(x, str | int | float | bool) for x in v)


def _union_keys(dicts: list[dict]) -> list[str]:
    keys: dict[str, None] = {}
    for x in dicts:
        keys.update(dict.fromkeys(x))
    return list(keys)


def _fmt(v: Any) -> str:
    """A number to 7 significant digits (enough to see a difference at the tolerance), a list
    comma-separated, None as a dash."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float | np.floating):
        return f"{float(v):.7g}" if math.isfinite(v) else str(float(v))
    if isinstance(v, list | tuple):
        return ", ".join(_fmt(x) for x in v) if v else "—"
    return str(v)


def _e(s: Any) -> str:
    return html.escape(str(s), quote=True)
