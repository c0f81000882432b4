"""What a reader sees: verdict words instead of emoji in every Markdown the CLI prints, and a
typeset (TeX) form of every certificate condition for the reports."""

from __future__ import annotations

import io
import re

import pytest

from drmpc_verify.certify.certificate import certify
from drmpc_verify.certify.tex import RELATION_TEX, relation_math, relation_tex
from drmpc_verify.cli.main import main
from drmpc_verify.scenario import Reading, preset, preset_names

#: Pictographs and emoji (Misc Symbols, Dingbats, arrows/stars of U+2B00, the emoji planes),
#: the emoji variation selector, and the emoji of Misc Technical (watch, hourglass, media keys).
EMOJI = re.compile(
    "[\u2600-\u27bf\u2b00-\u2bff\U0001f000-\U0001faff\ufe0f\u231a\u231b\u23e9-\u23fa]"
)
PRESETS = [*preset_names(), "paper-experiment-dob14", "paper-experiment-dob19"]


def _no_emoji(text: str, where: str) -> None:
    found = sorted(set(EMOJI.findall(text)))
    assert not found, f"{where}: emoji {found}"
    assert not [ch for ch in text if ord(ch) >= 0x2600 and ch not in "∅∪"], where


def test_the_emoji_pattern_sees_the_old_marks():
    for old in ("\u2705 holds", "\u274c fails", "\u2754 inconclusive", "\U0001f7e2"):
        assert EMOJI.search(old), old


@pytest.mark.parametrize("name", PRESETS)
def test_certificate_markdown_has_verdict_words_not_emoji(name, capsys):
    assert main(["certify", "--preset", name, "--format", "markdown"]) == 0
    out = capsys.readouterr().out
    _no_emoji(out, name)
    verdict = certify(preset(name)).verdict
    assert f"**Verdict: {verdict}**" in out
    rows = [ln for ln in out.splitlines() if ln.startswith("| `")]
    words = {"holds", "**fails**", "*inconclusive*"}
    marks = [ln.rstrip(" |").rsplit("| ", 1)[-1] for ln in rows if ln.count("|") > 9]
    assert marks and set(marks) <= words, set(marks) - words


def test_certify_table_and_design_markdown_have_no_emoji(tmp_path, capsys):
    assert main(["certify"]) == 0
    _no_emoji(capsys.readouterr().out, "certify table")
    sc = tmp_path / "m.toml"
    assert (
        main(
            ["scenario", "--preset", "paper-dob14", "--set", "disturbance.eta=0.0045"]
            + ["-o", str(sc), "-q"]
        )
        == 0
    )
    capsys.readouterr()
    argv = ["design", "--scenario", str(sc), "--reading-tightening", "symmetric"]
    argv += ["--reading-lambda-r", "tightened", "--format", "markdown", "-q"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    _no_emoji(out, "design")
    assert "**certified**" in out


def _all_conditions():
    for name in PRESETS:
        sc = preset(name)
        comps = ["held", "continuous"] + (["predictive"] if "dob19" in name else [])
        for t, lr in (("shift", "literal"), ("symmetric", "tightened")):
            for comp in comps:
                rd = Reading(tightening=t, lambda_r=lr, compensation=comp)
                d = certify(sc, reading=rd).to_dict()
                yield from d["conditions"]
                yield from d["checks"]


def test_every_condition_has_a_typeset_relation_mathtext_renders():
    mathtext = pytest.importorskip("matplotlib.mathtext")
    from matplotlib.font_manager import FontProperties

    seen = {}
    for c in _all_conditions():
        tex = relation_tex(c)
        assert tex is not None, f"{c['id']} ({c['relation']!r}) has no TeX form in RELATION_TEX"
        seen[(c["id"], c["relation"])] = tex
    for key, tex in seen.items():
        assert "|" not in tex.replace("\\|", ""), f"{key}: a bare | splits a Markdown table cell"
        mathtext.math_to_image(f"${tex}$", io.BytesIO(), prop=FontProperties(size=11), format="svg")
        assert relation_math({"id": key[0], "relation": key[1]}) == f"${tex}$"
    # nothing in the table is unused (a renamed condition would leave a stale entry)
    used = {k for k, _ in seen}
    assert set(RELATION_TEX) == used, set(RELATION_TEX) ^ used


def test_an_unknown_condition_falls_back_to_its_plain_relation():
    assert relation_tex({"id": "no.such", "relation": "x <= 1"}) is None
    assert relation_math({"id": "no.such", "relation": "x <= 1"}) == "`x <= 1`"
    assert relation_math({"id": "observer.hurwitz", "relation": "other"}) == "`other`"
