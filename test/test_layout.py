"""The package tree shows the data path: stage sub-packages, their import rules, no circles.

Each sub-package's ``__init__`` docstring states what it may import in a line
``May import: roll_predictor.a, roll_predictor.b`` (a paragraph of its own); this test
reads those lines and holds every module of the sub-package to them, then imports every module
and checks that the import graph of the whole package (module-level and function-level imports
alike) has no circle.
"""

import ast
import importlib
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = "roll_predictor"
STAGES = ("model", "estimation", "learning", "prediction")
#: Modules that only the ROS shell, the bag tooling and the survey may import.
MIDDLEWARE = {"rclpy", "rosbags", "dask", "distributed"}


def _modules() -> dict[str, tuple[Path, bool]]:
    found = {}
    for path in sorted((REPO / PKG).rglob("*.py")):
        parts = list(path.relative_to(REPO).with_suffix("").parts)
        package = parts[-1] == "__init__"
        found[".".join(parts[:-1] if package else parts)] = (path, package)
    return found


MODULES = _modules()


def _resolve(module: str | None, level: int, current: str, package: bool) -> str:
    if level == 0:
        return module or ""
    base = current.split(".")[: None if package else -1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([module] if module else []))


def _imports(name: str) -> set[str]:
    """Modules of the package and top-level third-party names that ``name`` imports."""
    path, package = MODULES[name]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            target = _resolve(node.module, node.level, name, package)
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in MODULES else target)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def _group(name: str) -> str:
    """Return the sub-package (or root module) that a module belongs to."""
    return ".".join(name.split(".")[:2])


def _rules() -> dict[str, set[str]]:
    rules = {}
    for name, (path, package) in MODULES.items():
        if not package or name == PKG:
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        match = re.search(r"^May import: (.+?)(?:\n\n|\Z)", doc, re.MULTILINE | re.DOTALL)
        assert match, f"{path.relative_to(REPO)}: the docstring has no 'May import:' line"
        allowed = " ".join(match.group(1).split()).rstrip(".")
        rules[name] = (set() if allowed == f"nothing of {PKG}"
                       else {a.strip() for a in allowed.split(",")})
    return rules


def test_the_core_is_split_by_stage():
    for stage in STAGES:
        assert f"{PKG}.{stage}" in MODULES, f"no {stage}/ sub-package"
    root = {n for n in MODULES if n.count(".") == 1 and not MODULES[n][1]}
    core_left = root - {f"{PKG}.{n}" for n in (
        "__main__", "cli", "configs", "message_values", "offline", "params", "pipeline",
        "plots", "ranges", "inputs")}
    assert not core_left, f"modules beside the stages that belong in one: {sorted(core_left)}"


@pytest.mark.parametrize("package", sorted(_rules()))
def test_a_sub_package_imports_only_what_its_docstring_allows(package):
    allowed = _rules()[package] | {package}
    for name in MODULES:
        if name != package and not name.startswith(package + "."):
            continue
        for target in _imports(name):
            if target.startswith(PKG + "."):
                assert _group(target) in allowed, f"{name} imports {target}"
            elif target.split(".")[0] in MIDDLEWARE:
                assert package.split(".")[1] in {"ros", "bag", "survey"}, \
                    f"{name} imports {target}"


def test_the_package_has_no_import_circle():
    graph = {name: {t for t in _imports(name) if t in MODULES and t != name}
             for name in MODULES}
    # an __init__ re-exporting its own modules is no circle through the package
    for name, (_, package) in MODULES.items():
        if package:
            graph[name] = {t for t in graph[name] if not t.startswith(name + ".")}
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(node: str) -> None:  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for name in graph:
        if name not in index:
            visit(name)
    assert not circles, f"import circles: {circles}"


@pytest.mark.parametrize("name", sorted(n for n in MODULES if not n.startswith(f"{PKG}.ros")
                                        and not n.startswith(f"{PKG}.bag.replay")))
def test_every_module_imports(name):
    importlib.import_module(name)
