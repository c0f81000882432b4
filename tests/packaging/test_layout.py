"""The layout rules of ``tests/README.md`` and issue #12, checked on the tree.

- ``tests/<dir>/`` exists only for a subpackage ``drmpc_verify/<dir>/`` (or a suite that spans
  the package: ``soundness``, ``packaging``), and ``tests/test_<name>.py`` at the top only for a
  top-level module ``drmpc_verify/<name>.py`` (or a concept of one, ``test_<module>_<concept>``);
- no module of the package is over 800 lines;
- the package has no import cycle between its modules (top-level imports only: an import
  inside a function is a deliberate late binding).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "drmpc_verify"
TESTS = ROOT / "tests"

#: test folders that are not a subpackage: suites spanning the package
SPANNING = {"soundness", "packaging", "data", "counterexamples"}


def _subpackages() -> set[str]:
    return {p.name for p in PKG.iterdir() if (p / "__init__.py").is_file()}


def _top_modules() -> set[str]:
    return {p.stem for p in PKG.glob("*.py") if not p.stem.startswith("__")}


def test_test_folders_mirror_the_subpackages():
    folders = {p.name for p in TESTS.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))}
    stray = folders - _subpackages() - SPANNING
    assert not stray, f"tests/ folders with no subpackage drmpc_verify/<name>/: {sorted(stray)}"
    for d in folders - {"data", "counterexamples"}:
        assert (TESTS / d / "__init__.py").is_file(), f"tests/{d}/ lacks __init__.py"


def test_top_level_tests_name_a_top_level_module():
    mods = _top_modules()
    stray = []
    for p in TESTS.glob("test_*.py"):
        name = p.stem.removeprefix("test_")
        if not any(name == m or name.startswith(m + "_") for m in mods):
            stray.append(p.name)
    assert not stray, (
        f"tests/{stray} name no top-level module of drmpc_verify; a subpackage's tests go in "
        "tests/<subpackage>/ (tests/README.md)"
    )


def test_no_module_over_800_lines():
    long = {
        str(p.relative_to(ROOT)): n
        for p in PKG.rglob("*.py")
        # the report notebooks are jupytext documents (prose + cells), not modules
        if "notebooks" not in p.parts
        and (n := len(p.read_text(encoding="utf-8").splitlines())) > 800
    }
    assert not long, f"modules over 800 lines: {long}"


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _top_level_imports(path: Path, name: str) -> set[str]:
    """Modules of the package that ``path`` imports at module level (not in functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If):  # `if TYPE_CHECKING:` bodies are not run
                test = node.test
                if isinstance(test, ast.Name) and test.id == "TYPE_CHECKING":
                    visit(node.orelse)
                    continue
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names if a.name.startswith("drmpc_verify"))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = name.split(".") if is_pkg else name.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                if mod.startswith("drmpc_verify"):
                    out.add(mod)
                    out.update(f"{mod}.{a.name}" for a in node.names)

    visit(tree.body)
    return out


def test_no_import_cycle():
    files = {_module_name(p): p for p in PKG.rglob("*.py")}
    graph = {
        m: {d for d in _top_level_imports(p, m) if d in files and d != m} for m, p in files.items()
    }
    # a module imports its parent packages' __init__ when imported: those edges are not cycles
    # of the code, so only edges between distinct non-ancestor modules count.
    for m in graph:
        graph[m] = {d for d in graph[m] if not m.startswith(d + ".")}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (node -> successors) as a closed path, or None (depth-first)."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d) :] + [d]
            if d not in state and (c := dfs(d)):
                return c
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := dfs(m)):
            return cycle
    return None


def test_find_cycle_finds_one_and_only_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_top_level_imports_skip_function_bodies_and_type_checking(tmp_path):
    f = tmp_path / "m.py"
    f.write_text(
        "from typing import TYPE_CHECKING\nfrom drmpc_verify import io\n"
        "if TYPE_CHECKING:\n    from drmpc_verify import scenario\n"
        "def f():\n    from drmpc_verify import jsonio\n"
    )
    got = _top_level_imports(f, "drmpc_verify.m")
    assert "drmpc_verify.io" in got
    assert not any("scenario" in g or "jsonio" in g for g in got)


def _registered_names() -> set[str]:
    from drmpc_verify.mpc.controllers import controller_names
    from drmpc_verify.mpc.solvers import solver_names
    from drmpc_verify.paper.observers import observer_names

    return set(observer_names()) | set(controller_names()) | set(solver_names())


#: the registries themselves (and the files that register into them)
_REGISTRY_FILES = ("paper/observers/", "mpc/solvers/", "mpc/controllers.py")


def _name_comparisons(src: str, names: set[str]) -> list[int]:
    """Lines of ``src`` that compare something with a registered name (``== "dob14"``,
    ``in ("drmpc", "nominal")``, ``match``-free): dispatch by string."""

    def literals(node: ast.AST) -> set[str]:
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return {node.value}
        if isinstance(node, ast.Tuple | ast.List | ast.Set):
            return set().union(*(literals(e) for e in node.elts)) if node.elts else set()
        return set()

    lines = []
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, ast.Compare):
            ops_ok = all(isinstance(o, ast.Eq | ast.NotEq | ast.In | ast.NotIn) for o in node.ops)
            if ops_ok and any(literals(x) & names for x in [node.left, *node.comparators]):
                lines.append(node.lineno)
    return lines


def test_no_registered_name_is_compared_as_a_string_outside_its_registry():
    names = _registered_names()
    found = {}
    for p in PKG.rglob("*.py"):
        rel = p.relative_to(PKG).as_posix()
        if rel.startswith(_REGISTRY_FILES) or "notebooks" in p.parts:
            continue
        if hits := _name_comparisons(p.read_text(encoding="utf-8"), names):
            found[rel] = hits
    assert not found, f"dispatch on a registered name outside its registry: {found}"


def test_name_comparisons_sees_the_forms_it_must():
    names = {"dob14", "drmpc", "nominal"}
    src = 'a == "dob14"\nif c in ("drmpc", "nominal"): pass\nb = "dob14"\nd != "other"\n'
    assert _name_comparisons(src, names) == [1, 2]
