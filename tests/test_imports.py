"""The structure of the ``bid_wbc`` package: no import cycles, no oversized modules.

The import graph is read from the source with :mod:`ast` (nothing is imported): every
``import`` statement of every module, at module level or inside a function, class or
``if TYPE_CHECKING:`` block, is an edge, restricted to modules of ``bid_wbc``.  The rule:

* a node is a module file; package ``p`` stands for ``p/__init__.py``;
* ``import a.b.c`` is an edge to ``a.b.c`` (not to the packages ``a`` and ``a.b`` Python also
  runs on the way: counting those would make every package ``__init__`` that imports its
  submodules a false cycle);
* ``from X import y`` (relative ``X`` resolved against the importing module's package) is an
  edge to the submodule ``X.y`` when ``y`` is one, else to ``X``; ``from . import x`` inside
  package ``p`` is thus an edge to ``p.x``, not to ``p``.

A cycle under this rule is a real one: each edge means "the source runs the target's code".
A function-local import does not break a cycle, it only hides it until the function runs.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "bid_wbc"
MAX_LINES = 500



def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for every module of bid_wbc."""
    out: dict[str, Path] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The bid_wbc modules that module ``name`` (file ``path``) imports, anywhere in it."""
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                if node.level > 1:
                    base = base[:-(node.level - 1)]
                assert base, f"{path}: relative import beyond the top-level package"
                base_name = ".".join(base + ([node.module] if node.module else []))
            else:
                base_name = node.module or ""
            for alias in node.names:
                sub = f"{base_name}.{alias.name}"
                out.add(sub if sub in modules else base_name)
    return {target for target in out if target in modules and target != name}


def import_graph() -> dict[str, set[str]]:
    """Module -> the bid_wbc modules it imports (see the module docstring for the rule)."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a path [a, b, ..., a], or None (iterative depth-first search)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    for start in sorted(graph):
        if state.get(start):
            continue
        path = [start]
        stack = [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            for target in stack[-1]:
                if state.get(target) == 1:
                    return path[path.index(target):] + [target]
                if not state.get(target):
                    state[target] = 1
                    path.append(target)
                    stack.append(iter(sorted(graph[target])))
                    break
            else:
                state[path.pop()] = 2
                stack.pop()
    return None


def test_the_rule_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None
    modules = _modules()
    # a package's __init__ importing its submodules is an edge to each of them ...
    assert "bid_wbc.viz.scene" in import_graph()["bid_wbc.viz"]
    # ... and the graph knows the modules of every subpackage
    assert {"bid_wbc.robot", "bid_wbc.template.stones", "bid_wbc.viz.window"} <= set(modules)


def test_no_import_cycles():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_is_too_long():
    too_long = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        lines = len(path.read_text(encoding="utf-8").splitlines())
        if lines > MAX_LINES:
            too_long[rel] = lines
    assert not too_long, f"modules over {MAX_LINES} lines: {too_long}"

