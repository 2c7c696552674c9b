"""``check --html`` and ``figure8 --html``: one self-contained page for a CI artifact (issue 24, section 6).

The pages are read twice: by the standard library's ``html.parser`` (structure: the verdict, every
failure with its numbers, the provenance with the file hashes recomputed here, nothing loaded from
a network, every image a PNG in a data: URI, every string escaped) and by a real headless browser
(Debian's ``chromium``: the page renders, its images load, the verdict is inside the first
screen).  The failing check is a real one: MuJoCo given the reference model with its spring 1 %
stiffer (``--compare-model``), on a short list of cases so that the module stays cheap.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import io
import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from comparison import check as chk
from comparison import check_report as chk_report
from comparison.cli import main
from comparison.model import load_model, write_model_toml
from comparison.report_html import check_page, write_page
from tests.conftest import REFERENCE, ROOT

SECOND_ASSET = ROOT / "assets" / "fivelink_rear"
AWKWARD = '<img src="http://example.com/x.png"> & "quoted" </td>'     # a case name to be escaped
PASSED_RGB, FAILED_RGB = (0x1A, 0x7F, 0x37), (0xCF, 0x22, 0x2E)        # the verdict's backgrounds (CSS)


# -- a minimal DOM from html.parser ----------------------------------------------------------------

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class Node:
    def __init__(self, tag: str, attrs: dict, parent: Node | None):
        self.tag, self.attrs, self.parent, self.children = tag, attrs, parent, []

    def text(self) -> str:
        return "".join(c if isinstance(c, str) else c.text() for c in self.children)

    def iter(self, tag: str | None = None):
        for c in self.children:
            if isinstance(c, Node):
                if tag is None or c.tag == tag:
                    yield c
                yield from c.iter(tag)

    def by_id(self, ident: str) -> Node:
        found = [n for n in self.iter() if n.attrs.get("id") == ident]
        assert len(found) == 1, f"{len(found)} elements with id {ident!r}"
        return found[0]


class Tree(HTMLParser):
    """Parses a page into :class:`Node` s; an end tag that closes anything but the open element
    is recorded in ``mismatches`` (the page must be well formed)."""

    def __init__(self, text: str):
        super().__init__(convert_charrefs=True)
        self.root = self.current = Node("#document", {}, None)
        self.mismatches: list[str] = []
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        node = Node(tag, dict(attrs), self.current)
        self.current.children.append(node)
        if tag not in VOID:
            self.current = node

    def handle_startendtag(self, tag, attrs):
        self.current.children.append(Node(tag, dict(attrs), self.current))

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if tag != self.current.tag:
            self.mismatches.append(f"</{tag}> closes <{self.current.tag}>")
            return
        self.current = self.current.parent

    def handle_data(self, data):
        self.current.children.append(data)


def parse(path: Path) -> Node:
    tree = Tree(path.read_text(encoding="utf-8"))
    assert tree.mismatches == [] and tree.current is tree.root, tree.mismatches[:5]
    return tree.root


# -- the pages, made once --------------------------------------------------------------------------


def _few_cases(monkeypatch) -> None:
    """The check's suite cut to three vertical cases and one case with an awkward name."""
    real = chk.check_cases

    def cases(model, vertical_points=chk.VERTICAL_POINTS):
        return [c for c in real(model, vertical_points=3) if c.group == "vertical"] + [
            chk_report.Case(AWKWARD, "model", (0.0, 0.0, 2620.0), (0.0, 0.0, 2620.0))]

    monkeypatch.setattr(chk, "check_cases", cases)


def _main_quiet(argv) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


@pytest.fixture(scope="module")
def failing_check(tmp_path_factory):
    """``check --html --json`` with MuJoCo given a spring 1 % stiffer: (exit code, JSON, page)."""
    tmp = tmp_path_factory.mktemp("failing_check")
    model = load_model(REFERENCE)
    k = model.element("spring").params["stiffness_n_per_mm"]
    variant = write_model_toml(model.with_params({"spring": {"stiffness_n_per_mm": 1.01 * k}}, name="stiffer_spring"),
                               tmp / "stiffer").parent
    page = tmp / "deep" / "check.html"           # its folder made when written
    with pytest.MonkeyPatch.context() as mp:
        _few_cases(mp)
        code, out = _main_quiet(["check", "--solvers", "analytic,mujoco", "--no-kc", "--compare-model",
                                 f"mujoco={variant}", "--json", "--html", str(page)])
    return code, json.loads(out), page


@pytest.fixture(scope="module")
def passing_check(tmp_path_factory):
    """A passing check of a second asset, its page written by the module's own functions."""
    model = load_model(SECOND_ASSET)
    cases = [c for c in chk.check_cases(model, vertical_points=3) if c.group == "vertical"]
    rep = chk.run_check(model, ("analytic", "mujoco"), cases=cases, with_kc=False)
    page = write_page(tmp_path_factory.mktemp("passing_check") / "check.html", check_page(rep, model))
    return rep, model, page


@pytest.fixture(scope="module")
def failing_figure8(tmp_path_factory):
    """``figure8 --html`` at a tolerance below the solvers' real agreement: it fails at every point."""
    tmp = tmp_path_factory.mktemp("figure8")
    page = tmp / "figure8.html"
    code, out = _main_quiet(["figure8", "--fz", "0:5000:2500", "--solvers", "analytic,mujoco", "--workers", "1",
                             "--no-progress", "--tolerance-mm", "1e-15", "--out", str(tmp / "out"), "--html", str(page)])
    return code, out, page, tmp / "out" / "figure8_alexandru2022_2sr1ss.png"


# -- structure ---------------------------------------------------------------------------------------


def _verdict(root: Node) -> Node:
    v = root.by_id("verdict")
    assert v.tag == "header"
    return v


def _failure_rows(root: Node) -> list[dict[str, str]]:
    section = root.by_id("failures")
    first = next(section.iter("tr"), None)
    if first is None:
        return []
    head = [th.text() for th in first.iter("th")]
    rows = [tr for tr in section.iter("tr") if "failure" in tr.attrs.get("class", "").split()]
    return [dict(zip(head, (td.text() for td in tr.iter("td")), strict=True)) for tr in rows]


def test_failing_check_page_lists_every_failure_with_its_numbers(failing_check):
    code, rep, page = failing_check
    assert code == 1 and rep["passed"] is False
    root = parse(page)
    v = _verdict(root)
    assert v.attrs["class"] == "failed" and v.attrs["data-passed"] == "false"
    assert v.text().lstrip().startswith("FAILED")
    c = rep["counts"]
    assert f"failures: {c['failures']}" in v.text() and f"failed cases: {c['failed_cases']}" in v.text()
    rows = _failure_rows(root)
    assert len(rows) == len(rep["failures"]) == c["failures"] > 0
    for row, f in zip(rows, rep["failures"], strict=True):
        assert row["case"] == f["case"] and row["quantity"] == f["quantity"] and row["message"] == f["message"]
        if f["value"] is not None:
            assert float(row["value"]) == pytest.approx(f["value"], rel=1e-6)
            assert float(row["tolerance"]) == f["tolerance"]
    # the stiffer spring: every case's Z_G disagrees, beyond the tolerance, and the spring is named
    z = [r for r in rows if r["quantity"] == "z_g_mm"]
    assert {r["case"] for r in z} == {cs["name"] for cs in rep["cases"]}
    assert all(float(r["value"]) > float(r["tolerance"]) for r in z)
    assert all("spring" in r["message"] for r in z)
    failed = [tr for tr in root.by_id("cases").iter("tr") if tr.attrs.get("class") == "failed"]
    assert len(failed) == c["failed_cases"]


def test_passing_check_page_says_passed(passing_check):
    rep, _, page = passing_check
    assert rep.passed
    root = parse(page)
    v = _verdict(root)
    assert v.attrs["class"] == "passed" and v.text().lstrip().startswith("PASSED")
    assert rep.summary_line() in v.text()
    assert _failure_rows(root) == [] and "Failures (0)" in root.by_id("failures").text()
    cells = [[td.text() for td in tr.iter("td")] for tr in root.by_id("cases").iter("tr")]
    assert [row[:3] for row in cells if row] == [[c.case.name, c.case.group, "ok"] for c in rep.cases]


def test_failing_figure8_page(failing_figure8):
    code, out, page, png = failing_figure8
    assert code == 1 and f"wrote {page}" in out
    root = parse(page)
    v = _verdict(root)
    assert v.attrs["class"] == "failed" and out.splitlines()[-1] in v.text()   # the printed verdict line
    rows = _failure_rows(root)
    assert len(rows) == 3 and {r["case"] for r in rows} == {"Fz 0 N", "Fz 2500 N", "Fz 5000 N"}
    assert all(float(r["value"]) > float(r["tolerance"]) == 1e-15 for r in rows)
    # the page's image is figure8's PNG itself, byte for byte
    (img,) = list(root.iter("img"))
    assert base64.b64decode(img.attrs["src"].split(",", 1)[1]) == png.read_bytes()
    assert "max_abs_dz_mm" in root.by_id("summary").text()


@pytest.mark.parametrize("which", ["failing_check", "passing_check", "failing_figure8"])
def test_page_is_self_contained(which, request):
    """No network: no script, stylesheet link or frame; every src/href and the CSS free of URLs;
    every image a data: URI that decodes to a valid PNG."""
    from PIL import Image

    page = request.getfixturevalue(which)[2]
    root = parse(page)
    assert not [n.tag for n in root.iter() if n.tag in ("script", "link", "iframe", "object", "embed", "base")]
    for n in root.iter():
        for attr in ("src", "href", "srcset", "action", "poster", "data", "background"):
            value = n.attrs.get(attr)
            assert value is None or value.startswith("data:") or value.startswith("#"), (n.tag, attr, value[:80])
    ids = {n.attrs.get("id") for n in root.iter()}
    links = [a.attrs["href"] for a in root.iter("a")]
    assert links and all(h.startswith("#") and h[1:] in ids for h in links), links   # in-page links only
    css = "".join(n.text() for n in root.iter("style"))
    assert "url(" not in css and "@import" not in css
    csp = [m.attrs["content"] for m in root.iter("meta") if m.attrs.get("http-equiv") == "Content-Security-Policy"]
    assert csp and "default-src 'none'" in csp[0]
    imgs = list(root.iter("img"))
    assert imgs
    for img in imgs:
        head, data = img.attrs["src"].split(",", 1)
        assert head == "data:image/png;base64"
        raw = base64.b64decode(data, validate=True)
        assert raw.startswith(b"\x89PNG\r\n\x1a\n")
        with Image.open(io.BytesIO(raw)) as im:
            im.verify()
        with Image.open(io.BytesIO(raw)) as im:
            assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 300


def test_every_string_is_escaped(failing_check):
    """A case name holding markup shows as text: no element is made of it."""
    root = parse(failing_check[2])
    assert AWKWARD in [r["case"] for r in _failure_rows(root)]
    assert [img.attrs["src"][:5] for img in root.iter("img")] == ["data:"]


def test_provenance_names_the_model_and_its_file_hashes(failing_check, passing_check):
    """The hashes are recomputed here from the files; the README's provenance is quoted."""
    for page, folder, readme_phrase in ((failing_check[2], REFERENCE, "the paper's Table 1"),
                                        (passing_check[2], SECOND_ASSET, None)):
        prov = parse(page).by_id("provenance").text()
        assert hashlib.sha256((folder / "model.toml").read_bytes()).hexdigest() in prov
        assert hashlib.sha256((folder / "README.md").read_bytes()).hexdigest() in prov
        assert str(folder.resolve()) in prov
        title = (folder / "README.md").read_text().splitlines()[0].lstrip("# ")
        assert title in prov
        if readme_phrase:
            assert readme_phrase in prov
    # the README's provenance table is a table on the page, one row per item
    prov = parse(failing_check[2]).by_id("provenance")
    tables = [[[c.text() for c in tr.iter() if c.tag in ("th", "td")] for tr in t.iter("tr")] for t in prov.iter("table")]
    (readme_table,) = [t for t in tables if t[0] == ["data", "source"]]
    assert readme_table[1][0] == "hardpoints (`[hardpoints]`)" and "Table 1" in readme_table[1][1]
    # with --compare-model the variant each solver read is told apart
    header = [th.text() for th in next(prov.iter("tr")).iter("th")]
    assert header == ["", "analytic", "mujoco"]
    assert "stiffer_spring" in prov.text()


def test_new_report_fields_appear_without_page_changes(passing_check, monkeypatch):
    """The page reads the report generically: a new failure key, a new verdict kind and a new
    top-level entry show up as they are."""
    rep, model, _ = passing_check
    monkeypatch.setattr("comparison.report_html.check_sweep_png", lambda *a: (None, "not drawn in this test"))

    class Extended:
        def __getattr__(self, name):
            return getattr(rep, name)

        def to_dict(self):
            d = rep.to_dict()
            d["failures"] = [{"case": "reference: Table 2", "quantity": "reference_z_g_mm", "value": 0.125,
                              "tolerance": 0.02, "message": "analytic vs the paper", "kind": "reference"}]
            d["verdict_kinds"] = {"cross-check": 3, "reference": 1}
            return d

    root = Tree(check_page(Extended(), model)).root
    (row,) = _failure_rows(root)
    assert row["kind"] == "reference" and float(row["value"]) == 0.125
    assert "verdict_kinds" in root.by_id("more").text() and "cross-check" in root.by_id("more").text()


# -- bad output paths: checked before any work ---------------------------------------------------------


def test_html_path_checked_before_the_work(capsys, tmp_path, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("the work started before --html was checked")

    monkeypatch.setattr(chk, "run_check", no_work)
    monkeypatch.setattr("comparison.crosscheck.run_sweep", no_work)
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for argv, message in ((["check", "--html", str(tmp_path)], "--html '"),
                          (["check", "--html", str(blocker / "r.html")], "the folder of --html"),
                          (["figure8", "--out", str(tmp_path / "o"), "--html", str(tmp_path)], "--html '")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


# -- in a real browser -----------------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--window-size=1280,800"]
# Appended to a copy of the page for the browser (the page itself has no script, and its policy
# forbids one): after load it writes into the DOM whether every image decoded and where the
# verdict ends, so that --dump-dom carries the answer.
PROBE = """<script>
window.addEventListener("load", () => {
  const b = document.body.dataset, imgs = Array.from(document.images);
  const r = document.getElementById("verdict").getBoundingClientRect();
  b.images = imgs.length;
  b.imagesLoaded = imgs.length > 0 && imgs.every(i => i.complete && i.naturalWidth > 0);
  b.verdictTop = r.top; b.verdictBottom = r.bottom; b.viewportHeight = window.innerHeight;
});
</script>"""


def _probed(page: Path, folder: Path) -> Path:
    text = page.read_text(encoding="utf-8")
    assert text.count("default-src 'none';") == 1 and text.count("</body>") == 1
    text = text.replace("default-src 'none';", "default-src 'none'; script-src 'unsafe-inline';")
    out = folder / page.name
    out.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    return out


@pytest.mark.skipif(CHROMIUM is None, reason="no 'chromium' binary on PATH (Debian: apt-get install chromium; "
                                             ".ci/setup installs it when run as root)")
def test_pages_render_in_a_headless_browser(failing_check, passing_check):
    """A failing and a passing page in Chromium (both at once): the images load, the verdict is
    inside the first screen, and the screenshot's top band is the verdict's red or green."""
    from PIL import Image

    pages = {"failed": failing_check[2], "passed": passing_check[2]}
    with tempfile.TemporaryDirectory(prefix="html-browser-") as tmp:
        tmp = Path(tmp)
        runs = {}
        for verdict, page in pages.items():
            folder = tmp / verdict
            folder.mkdir()
            probed = _probed(page, folder)
            cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={folder / 'profile'}", f"--screenshot={folder / 'shot.png'}",
                   "--dump-dom", probed.as_uri()]
            runs[verdict] = (folder, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
        for verdict, (folder, proc) in runs.items():
            dom, _ = proc.communicate(timeout=60)
            assert proc.returncode == 0, f"chromium exited {proc.returncode} on the {verdict} page"
            body = re.search(r"<body([^>]*)>", dom)
            assert body, dom[:300]
            attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', body.group(1)))
            assert attrs.get("images-loaded") == "true" and int(attrs["images"]) >= 1, attrs
            assert float(attrs["verdict-top"]) >= 0 and float(attrs["verdict-bottom"]) <= float(attrs["viewport-height"])
            assert verdict.upper() in dom
            with Image.open(folder / "shot.png") as im:
                band = np.asarray(im.convert("RGB"))[10:150, :1000].reshape(-1, 3)
            colour = np.array(FAILED_RGB if verdict == "failed" else PASSED_RGB)
            share = float(np.mean(np.all(np.abs(band.astype(int) - colour) <= 3, axis=1)))
            assert share > 0.5, f"{verdict}: the verdict colour covers {share:.0%} of the top band"
