"""Code-shape rules of issue #12, checked on the package's source (no tool beyond ``ast``).

- no function over 80 lines (docstring included) unless a ``# long-function: <reason>``
  comment stands directly above it (above its decorators);
- no block of six significant lines repeated verbatim in the package (blank lines, comments,
  imports and lone brackets are passed over, white space is folded: the rule of the
  ``duplicates`` tool for identical runs).
"""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "drmpc_verify"
MAX_LINES = 80
WINDOW = 6
REASON = re.compile(r"#\s*long-function:\s*\S")


def _sources() -> dict[str, str]:
    return {
        p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8")
        for p in sorted(PKG.rglob("*.py"))
    }


def long_functions(src: str) -> list[tuple[str, int, int]]:
    """``(name, line, length)`` of every function over :data:`MAX_LINES` without a reason."""
    lines = src.splitlines()
    out = []
    for node in ast.walk(ast.parse(src)):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        n = (node.end_lineno or node.lineno) - node.lineno + 1
        if n <= MAX_LINES:
            continue
        first = min([d.lineno for d in node.decorator_list] + [node.lineno])
        k = first - 2  # the comment block directly above the def (or its decorators)
        block = []
        while k >= 0 and lines[k].lstrip().startswith("#"):
            block.append(lines[k])
            k -= 1
        if not any(REASON.search(c) for c in block):
            out.append((node.name, node.lineno, n))
    return out


def test_no_long_function_without_a_reason():
    found = {f: hits for f, s in _sources().items() if (hits := long_functions(s))}
    assert not found, (
        f"functions over {MAX_LINES} lines with no '# long-function: <reason>' above them: {found}"
    )


def _significant(src: str) -> list[tuple[int, str]]:
    out = []
    for i, ln in enumerate(src.splitlines(), 1):
        s = ln.strip()
        if not s or s.startswith("#") or s.startswith(("import ", "from ")):
            continue
        if re.fullmatch(r"[()\[\]{},:]+", s):
            continue
        out.append((i, " ".join(s.split())))
    return out


def repeated_blocks(sources: dict[str, str]) -> list[tuple[str, int, str, int]]:
    """Pairs of places ``(file, line, file, line)`` that share a run of :data:`WINDOW` lines."""
    seen: dict[tuple[str, ...], list[tuple[str, int]]] = defaultdict(list)
    for f, src in sources.items():
        sig = _significant(src)
        for k in range(len(sig) - WINDOW + 1):
            seen[tuple(t for _, t in sig[k : k + WINDOW])].append((f, sig[k][0]))
    pairs: dict[tuple[str, str], tuple[str, int, str, int]] = {}
    for locs in seen.values():
        for i, a in enumerate(locs):
            for b in locs[i + 1 :]:
                pairs.setdefault((a[0], b[0]), (a[0], a[1], b[0], b[1]))
    return sorted(pairs.values())


#: pairs of files allowed to share a 6-line block, each with the reason (declarative text that
#: factoring would make harder to read, or signatures a protocol requires)
ALLOWED: dict[tuple[str, str], str] = {
    ("drmpc_verify/margins.py", "drmpc_verify/margins.py"): (
        "the keyword-only signatures of the public margins() and sweep2()"
    ),
    ("drmpc_verify/monitors/candidate.py", "drmpc_verify/monitors/candidate.py"): (
        "the signatures of candidate_31 and its batched form candidates_31"
    ),
    ("drmpc_verify/paper/observers/_base.py", "drmpc_verify/paper/observers/dob14.py"): (
        "an ObserverType subclass overrides the protocol's certificate_error_bounds signature"
    ),
    ("drmpc_verify/paper/observers/_base.py", "drmpc_verify/paper/observers/dob19.py"): (
        "an ObserverType subclass overrides the protocol's certificate_error_bounds signature"
    ),
    ("drmpc_verify/paper/observers/dob14.py", "drmpc_verify/paper/observers/dob19.py"): (
        "both override the protocol's certificate_error_bounds signature"
    ),
    ("drmpc_verify/design/explain.py", "drmpc_verify/design/search.py"): (
        "parenthesised import lists of the same design internals"
    ),
}


def test_no_block_of_six_lines_repeated_in_the_package():
    found = [r for r in repeated_blocks(_sources()) if (r[0], r[2]) not in ALLOWED]
    assert not found, "repeated 6-line blocks: " + "; ".join(
        f"{a}:{la} ~ {b}:{lb}" for a, la, b, lb in found
    )


def test_the_checks_see_what_they_must():
    body = "\n".join(f"    x{i} = {i}" for i in range(85))
    assert long_functions(f"def f():\n{body}\n") == [("f", 1, 86)]
    assert long_functions(f"# long-function: one CasADi graph\ndef f():\n{body}\n") == []
    two = f"# long-function: one CasADi graph,\n# built in order\ndef f():\n{body}\n"
    assert long_functions(two) == []
    assert long_functions(f"# long-function: x\n\ndef f():\n{body}\n") == [("f", 3, 86)]
    block = "".join(f"a{i} = f({i})\n" for i in range(6))
    assert repeated_blocks({"x.py": block, "y.py": "\n# c\n" + block})[0][::2] == ("x.py", "y.py")
    assert repeated_blocks({"x.py": block, "y.py": block.replace("5", "6")}) == []
