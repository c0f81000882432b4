"""Reports: every notebook executes in quick mode through the builder the CLI uses; the HTML has
its sections and embedded figures; a failing cell stops the build, names notebook and cell, and
leaves nothing half-written."""

from __future__ import annotations

import json
import re

import pytest

from drmpc_verify.cli.main import main
from drmpc_verify.errors import OptionError, ReportError
from drmpc_verify.report.build import (
    SUMMARY_MIME,
    build_reports,
    default_notebooks_dir,
    notebook_names,
)

pytestmark = pytest.mark.notebooks

#: Section headings each report must contain (the notebooks' own Markdown).
SECTIONS = {
    "certificate": [
        "Feasibility certificate",
        "Verdicts at a glance",
        "Condition tables",
        "The admissible (varrho, eps) region",
        "The transient bound",
    ],
    "audit": [
        "Audit of the paper",
        "A. Printed numbers",
        "B. The design of Sec. VI",
        "C. Internal consistency",
        "D. Remark 2",
        "E. Qualitative statements",
        "The ledger",
    ],
    "reproduction": [
        "Reproduction of Sec. VI",
        "Figs. 3 and 6",
        "Figs. 4 and 7",
        "Figs. 5 and 8",
        "Figs. 9 and 10",
    ],
    "design": [
        "Design trade-offs",
        "Transient peak against observer speed",
        "The admissible disturbance bound",
        "Proposed designs next to the paper",
    ],
    "properties": [
        "Properties and counterexamples",
        "The claims",
        "Stored counterexamples, replayed",
    ],
}
#: Reports that must embed at least this many figures when their layer exists.
MIN_FIGURES = {"certificate": 3, "audit": 2, "reproduction": 6, "design": 3, "properties": 1}
# No timed assertion here: the build's speed is measured by benchmarks/bench_report.py.

IMG = re.compile(r'<img[^>]+src="data:image/png;base64,[A-Za-z0-9+/=]{200,}')


def _write(d, name, text):
    d.mkdir(parents=True, exist_ok=True)
    (d / f"{name}.py").write_text(text, encoding="utf-8")


GOOD = """# %% [markdown]
# # Tiny report

# %% tags=["parameters"]
SCENARIO_FILES = {}
QUICK = False
DURATION = None

# %%
import matplotlib.pyplot as plt
from drmpc_verify.report.build import emit_summary, load_scenarios, md
scs = load_scenarios(SCENARIO_FILES)
fig, ax = plt.subplots()
ax.plot([0, 1], [1, 0], label="line")
ax.set_xlabel("t (s)"); ax.set_ylabel("y (m)"); ax.legend()
plt.show()
md(f"## Computed section\\n\\nQUICK = {QUICK}")

# %%
emit_summary(f"tiny ok: {sorted(scs)}", quick=QUICK, duration=DURATION, names=sorted(scs))
"""

BROKEN = """# %% tags=["parameters"]
QUICK = False

# %%
x = 1

# %%
raise ValueError("deliberate failure")
"""


# --------------------------------------------------------------------------- the real notebooks
@pytest.fixture(scope="module")
def quick_build(tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    lines: list[str] = []
    build = build_reports(None, out_dir=out, quick=True, progress=lines.append)
    return build, lines


@pytest.mark.slow
def test_every_notebook_builds_in_quick_mode(quick_build):
    build, lines = quick_build
    names = notebook_names()
    assert [r.name for r in build.reports] == names
    for name in ("certificate", "audit"):
        assert name in names
    assert any("done in" in ln for ln in lines)  # progress was reported


@pytest.mark.slow
def test_html_has_sections_and_embedded_figures(quick_build):
    build, _ = quick_build
    for r in build.reports:
        html = r.html.read_text(encoding="utf-8")
        assert r.html.parent == build.out_dir
        for heading in SECTIONS.get(r.name, []):
            assert heading in html, f"{r.name}: section {heading!r} missing"
        # no error output and no leftover summary payload
        assert "Traceback (most recent call last)" not in html
        assert not re.search(r'<(script|link)[^>]+(src|href)="https?://', html), (
            f"{r.name}: the HTML loads something from the network"
        )
        assert SUMMARY_MIME not in html
        if r.status == "complete":
            need = MIN_FIGURES.get(r.name, 1)
            assert len(IMG.findall(html)) >= need, f"{r.name}: fewer than {need} figures"
            assert r.figures >= need
        else:  # a layer it needs is missing: the report says so instead of faking results
            assert r.status == "layer-missing"
            assert "not in this build" in html or "missing" in html


@pytest.mark.slow
def test_index_links_every_report_with_a_verdict_line(quick_build):
    build, _ = quick_build
    index = build.index.read_text(encoding="utf-8")
    data = json.loads((build.out_dir / "index.json").read_text(encoding="utf-8"))
    assert [e["name"] for e in data["reports"]] == [r.name for r in build.reports]
    for r in build.reports:
        assert f'href="{r.html.name}"' in index
        assert r.line and r.line != "(the notebook emitted no summary)"
    cert = build.report("certificate").summary
    assert set(cert["verdicts"]) == {"paper-dob14", "paper-dob19"}
    assert all(len(v) == 4 for v in cert["verdicts"].values())  # 2 tightenings x 2 lambda_r


@pytest.mark.slow
def test_audit_ledger_is_consistent(quick_build):
    build, _ = quick_build
    s = build.report("audit").summary
    ledger = s["ledger"]
    counts = s["counts"]
    assert sum(counts.values()) == len(ledger)
    for v in ("reproduced", "refuted", "ambiguous", "not checkable"):
        assert counts[v] == sum(1 for x in ledger if x["verdict"] == v)
    # every ambiguous claim names its readings; the summary line carries the counts
    assert all(x["readings"] for x in ledger if x["verdict"] == "ambiguous")
    assert f"{counts['refuted']} refuted" in s["line"]
    by_claim = {x["claim"]: x["verdict"] for x in ledger}
    # claims whose verdict the toolkit computes independently of the paper
    b = [v for c, v in by_claim.items() if c.startswith("b = a/ρ")]
    assert b == ["refuted"]  # 0.13 / 0.0267 = 4.8689, printed 4.8598
    eta = [v for c, v in by_claim.items() if c.startswith("the disturbance (33) is bounded")]
    assert eta == ["refuted"]  # sup |d_v| of (33) exceeds 0.0042


# --------------------------------------------------------------------------- builder behaviour
def test_parameters_are_injected(tmp_path):
    nbd = tmp_path / "nb"
    _write(nbd, "tiny", GOOD)
    b = build_reports("paper-dob19", out_dir=tmp_path / "out", quick=True, notebooks_dir=nbd)
    r = b.report("tiny")
    assert r.summary["quick"] is True and r.summary["duration"] == 10.0
    assert r.summary["names"] == ["paper-dob19"]
    html = r.html.read_text(encoding="utf-8")
    assert "Computed section" in html and "QUICK = True" in html
    assert IMG.search(html)
    from drmpc_verify.scenario import preset

    f = tmp_path / "mine.toml"
    preset("paper-dob14").replace({"name": "mine"}).write_toml(f)
    assert (
        main(
            [
                "report",
                "--scenario",
                str(f),
                "--notebooks-dir",
                str(nbd),
                "--out",
                str(tmp_path / "out3"),
                "-q",
            ]
        )
        == 0
    )
    data = json.loads((tmp_path / "out3" / "index.json").read_text(encoding="utf-8"))
    assert data["reports"][0]["summary"]["names"] == ["mine"]
    b2 = build_reports(None, out_dir=tmp_path / "out", notebooks_dir=nbd, duration=5.0)
    assert b2.report("tiny").summary["names"] == ["paper-dob14", "paper-dob19"]
    assert b2.report("tiny").summary["duration"] == 5.0


def test_broken_notebook_fails_naming_notebook_and_cell(tmp_path):
    nbd = tmp_path / "nb"
    _write(nbd, "tiny", GOOD)
    _write(nbd, "broken", BROKEN)
    out = tmp_path / "out"
    out.mkdir()
    (out / "index.html").write_text("previous build", encoding="utf-8")
    with pytest.raises(ReportError) as ei:
        build_reports(
            None, notebooks=["tiny", "broken"], out_dir=out, quick=True, notebooks_dir=nbd
        )
    msg = str(ei.value)
    assert "'broken'" in msg and "cell 2 of broken.py" in msg, msg
    assert "ValueError" in msg and "deliberate failure" in msg
    assert "\n" not in msg
    # nothing half-written: the report that did build is not moved in, the old index stays
    assert sorted(p.name for p in out.iterdir()) == ["index.html"]
    assert (out / "index.html").read_text(encoding="utf-8") == "previous build"


def test_cli_exit_codes(tmp_path, capsys):
    nbd = tmp_path / "nb"
    _write(nbd, "broken", BROKEN)
    _write(nbd, "tiny", GOOD)
    out = tmp_path / "out"
    assert (
        main(
            ["report", "--notebooks-dir", str(nbd), "--notebook", "broken", "--out", str(out), "-q"]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert err.startswith("error: notebook 'broken' failed in cell 2")
    assert len(err.strip().splitlines()) == 1
    assert main(["report", "--preset", "no-such-preset", "--out", str(out)]) == 2
    assert (
        main(["report", "--notebooks-dir", str(nbd), "--notebook", "nope", "--out", str(out)]) == 2
    )
    assert main(["report", "--scenario", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert not out.exists() or not any(out.glob("*.html"))
    assert (
        main(
            [
                "report",
                "--notebooks-dir",
                str(nbd),
                "--notebook",
                "tiny",
                "--out",
                str(out),
                "--quick",
                "--preset",
                "paper-dob14",
            ]
        )
        == 0
    )
    cap = capsys.readouterr()
    assert "tiny ok: ['paper-dob14']" in cap.out
    assert "[1/1] tiny" in cap.err  # progress on stderr
    assert (out / "tiny.html").exists() and (out / "index.html").exists()


def test_unknown_notebook_and_missing_dir(tmp_path):
    with pytest.raises(OptionError):
        build_reports(None, notebooks=["no-such-report"], out_dir=tmp_path)
    with pytest.raises(ReportError, match="does not exist"):
        build_reports(None, out_dir=tmp_path, notebooks_dir=tmp_path / "missing")


def test_default_notebooks_are_percent_scripts():
    d = default_notebooks_dir()
    for name in ("certificate", "reproduction", "audit", "design", "properties"):
        p = d / f"{name}.py"
        assert p.exists(), f"notebooks/{name}.py is missing"
        text = p.read_text(encoding="utf-8")
        assert "# %%" in text and 'tags=["parameters"]' in text


# --------------------------------------------------------------------------- notebook helpers
def test_md_escape_keeps_code_and_breaks():
    from drmpc_verify.report.build import md_escape, md_table

    assert md_escape("p_rf(t_{k+1}) |x|") == "p\\_rf(t\\_{k+1}) \\|x\\|"
    assert md_escape("`a_b` and *c*") == "`a_b` and \\*c\\*"
    t = md_table(["a", "b"], [["x_1<br>y", 0.000123456]])
    assert "x\\_1<br>y" in t and "1.235e-04" in t


def test_layer_status_needs_an_importable_module_with_the_api(tmp_path):
    from drmpc_verify.report.build import layer_status

    assert layer_status("drmpc_verify.certify.certificate:certify") == (True, [])
    ok, missing = layer_status(
        "drmpc_verify.certify.certificate:no_such_function", "drmpc_verify.no_such_layer"
    )
    assert not ok and len(missing) == 2
    assert "no attribute no_such_function" in missing[0]
    assert "ModuleNotFoundError" in missing[1]


@pytest.mark.slow
def test_sec6_observations_recompute_from_the_arrays():
    """The Sec. VI comparison numbers against an independent recomputation on a real run."""
    import numpy as np

    from drmpc_verify.report.build import PAPER_ACTIVE_INTERVAL, sec6_claims, sec6_observations
    from drmpc_verify.scenario import preset
    from drmpc_verify.sim import simulate

    sc = preset("paper-dob14")
    r = simulate(sc, duration=2.0)
    o = sec6_observations(r, sc)
    K, delta = r.steps, r.delta
    tk = r.t[:K]
    active = np.flatnonzero(np.abs(np.asarray(r.tightened_index_u_star) - 1.0) <= 1e-6)
    if active.size:
        lo, hi = tk[active[0]], tk[active[-1]] + delta
        assert o["active_interval"] == pytest.approx([lo, hi], abs=1e-12)
        assert o["interval_error"] == pytest.approx(
            max(abs(lo - PAPER_ACTIVE_INTERVAL[0]), abs(hi - PAPER_ACTIVE_INTERVAL[1])), abs=1e-12
        )
        inside = (tk >= lo - 1e-12) & (tk < hi - 1e-12)
        assert o["max_applied_index_in_interval"] == pytest.approx(
            float(np.max(r.index_applied[inside])), rel=1e-12
        )
    assert o["p0"] == pytest.approx(float(np.linalg.norm(r.p_rf[0])), rel=1e-12)
    assert o["e0"] == pytest.approx(abs(float(r.e_dv[0])), rel=1e-12)
    rows = sec6_claims({"paper-dob14": (sc, r)})
    u_row = next(x for x in rows if "u_f ∈ U" in x["claim"])
    if o["max_applied_index_in_interval"] is not None:
        expect = "reproduced" if o["max_applied_index_in_interval"] <= 1 + 1e-6 else "refuted"
        assert u_row["verdict"] == expect


# --------------------------------------------------------------------------- what a reader sees
#: Emoji and pictographic symbols (they render as empty boxes without an emoji font).
EMOJI = re.compile("[\U0001f000-\U0001faff\u2600-\u27bf\u2b00-\u2bff]")
PNG = re.compile(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"')


def _pngs(html):
    import base64
    import io

    from PIL import Image

    for b in PNG.findall(html):
        yield Image.open(io.BytesIO(base64.b64decode(b))).convert("RGB")


@pytest.mark.slow
def test_reports_show_words_not_emoji_and_no_temporary_paths(quick_build):
    import tempfile

    build, _ = quick_build
    tmp = tempfile.gettempdir()
    for r in build.reports:
        html = r.html.read_text(encoding="utf-8")
        text = re.sub(r"<(script|style)\b.*?</\1>", "", html, flags=re.S)
        text = re.sub(r'src="data:[^"]*"', "", text)
        found = sorted(set(EMOJI.findall(text)))
        assert not found, f"{r.name}: emoji {found} in the page"
        assert ".report-build-" not in text, f"{r.name}: the build's temporary folder is shown"
        assert f"{tmp}/" not in text, f"{r.name}: a temporary path ({tmp}/...) is shown"


@pytest.mark.slow
def test_figures_are_not_cut_off(quick_build):
    """A figure whose content reaches the edge of its PNG was cut off when saved (the inline
    backend crops to the drawn extent plus padding, so the outermost pixels are background)."""
    import numpy as np

    build, _ = quick_build
    for r in build.reports:
        for k, im in enumerate(_pngs(r.html.read_text(encoding="utf-8"))):
            a = np.asarray(im, dtype=int)
            bg = a[0, 0]
            for side, strip in (("right", a[:, -2:]), ("bottom", a[-2:, :]), ("left", a[:, :2])):
                off = np.abs(strip - bg).max(axis=-1) > 40
                assert off.mean() < 0.01, f"{r.name}, figure {k}: content touches the {side} edge"


@pytest.mark.slow
def test_formulas_are_typeset_inside_the_page(quick_build):
    build, _ = quick_build
    total = 0
    for r in build.reports:
        html = r.html.read_text(encoding="utf-8")
        assert "tex-unrendered" not in html, f"{r.name}: a formula mathtext cannot typeset"
        total += html.count('class="math"')
    assert total >= 5  # the notebooks' formulas, rendered to SVG at build time


@pytest.mark.slow
def test_duration_dependent_verdicts_name_their_duration(quick_build):
    build, _ = quick_build
    ledger = build.report("audit").summary["ledger"]
    rows = [x for x in ledger if x["claim"].startswith("Figs. 9-10")]
    assert rows, "the Figs. 9-10 comparison is not in the ledger"
    for x in rows:
        assert re.search(r"over runs of [0-9.]+( s|, )", x["claim"]), x["claim"]
        assert "depends on the run length" in x["claim"]


@pytest.mark.slow
def test_audit_sections_show_their_rows_once(quick_build):
    build, _ = quick_build
    html = build.report("audit").html.read_text(encoding="utf-8")
    ledger = build.report("audit").summary["ledger"]
    heads = [m.start() for m in re.finditer(r"<h2[^>]*>[A-E]\. ", html)]
    assert len(heads) == 5
    bounds = [*heads, html.find("The ledger")]
    for i in range(5):
        part = html[bounds[i] : bounds[i + 1]]
        assert "<table" in part, f"section {'ABCDE'[i]} shows no claim"
    # the ledger gives the counts (one table), it does not repeat the rows of A-E
    tail = html[html.find("The ledger") :]
    assert tail.count("<table") == 1, "the ledger repeats the sections' tables"
    assert len(ledger) >= 10


def test_empty_axes_fail_the_build(tmp_path):
    nbd = tmp_path / "nb"
    _write(
        nbd,
        "empty",
        """# %% tags=["parameters"]
QUICK = False

# %%
import matplotlib.pyplot as plt
fig, axes = plt.subplots(1, 2)
axes[0].plot([0, 1], [0, 1])
axes[1].set_title("placeholder")
plt.show()
""",
    )
    with pytest.raises(ReportError, match=r"empty axes \('placeholder'\)"):
        build_reports(None, out_dir=tmp_path / "out", notebooks_dir=nbd, quick=True)


def test_parameters_cell_shows_no_temporary_path(tmp_path):
    nbd = tmp_path / "nb"
    _write(nbd, "tiny", GOOD)
    b = build_reports("paper-dob19", out_dir=tmp_path / "out", quick=True, notebooks_dir=nbd)
    html = b.report("tiny").html.read_text(encoding="utf-8")
    assert "Parameters injected" in html
    assert ".report-build-" not in html and "CACHE_DIR" not in html
    assert "00-paper-dob19.toml" in html  # the scenario file by name


def test_math_is_rendered_at_build_time():
    from drmpc_verify.report.html import _typeset_math

    html = "<p>bound $\\sup_t \\Vert e^{At} \\Vert$ and US$ 5</p><pre>$x$</pre>"
    out = _typeset_math(html)
    assert out.count('class="math"') == 1 and 'alt="\\sup_t \\Vert e^{At} \\Vert"' in out
    assert "data:image/svg+xml;base64," in out
    assert "US$ 5" in out and "<pre>$x$</pre>" in out
    assert "tex-unrendered" in _typeset_math("<p>$\\nosuchcommand{x}$</p>")


@pytest.mark.slow
def test_condition_tables_show_the_relations_typeset(quick_build):
    """The certificate report's condition tables: every cell of the relation column is a
    formula rendered at build time (an SVG picture), and no raw TeX (``^{``, ``\\sup``) is left
    in any table of the page."""
    build, _ = quick_build
    html = build.report("certificate").html.read_text(encoding="utf-8")
    part = html[html.find("Condition tables") : html.find("The admissible (varrho, eps) region")]
    tables = re.findall(r"<table.*?</table>", part, re.S)
    assert tables, "no condition table"
    n = 0
    for t in tables:
        head = re.findall(r"<th[^>]*>(.*?)</th>", t, re.S)
        col = head.index("relation")
        for row in re.findall(r"<tr>(.*?)</tr>", t, re.S)[1:]:
            cell = re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)[col]
            assert cell.startswith('<img class="math"') and "svg+xml;base64," in cell, cell[:200]
            n += 1
    assert n >= 40
    for t in re.findall(r"<table.*?</table>", html, re.S):
        shown = re.sub(r"<img[^>]*>", "", t)  # the pictures' alt text holds the TeX
        assert "^{" not in shown and "\\sup" not in shown and "\\Vert" not in shown, shown[:300]
