"""DESIGN.md section 2's import rules, read from the source: what each layer may import,
the rooms of stack/ (each imports only rooms below it), and no import circle anywhere."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from stack.paths import REPO_ROOT

OURS = {"stack", "robots", "policy", "safety", "twin"}
# layer -> top-level modules it must never import (anywhere in its files, lazily or not)
FORBIDDEN = {
    "policy": OURS - {"policy"} | {"mujoco", "zenoh", "rerun"},
    "twin": OURS - {"twin"},
    "robots": {"stack", "policy", "safety"},
    "safety": OURS - {"safety"} | {"torch", "mujoco", "zenoh", "rerun"},
}
# stack/'s rooms, bottom up (stack/README.md draws them): a room imports only its own
# modules and rooms on lower floors; rooms on one floor do not know each other.
FLOORS = [
    {"errors", "paths"},
    {"config"},
    {"executor", "faults"},
    {"runtime"},
    {"recorder", "transport", "data"},
    {"setup"},
    {"eval", "train", "bench"},
    {"drills"},
    {"commands"},
    {"cli"},
]
FLOOR = {room: i for i, rooms in enumerate(FLOORS) for room in rooms}


def imports(path: Path) -> set[str]:
    """Top-level names of every absolute import in a file."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO_ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    base = REPO_ROOT.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imported_modules(path: Path) -> set[str]:
    """Every project module a file imports (lazily, or for types only, too): `from a.b
    import c` is a.b.c when c is a module, else a.b."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            base = node.module
            if node.level:
                pkg = module_name(path).split(".")
                pkg = pkg if path.name == "__init__.py" else pkg[:-1]
                base = ".".join(pkg[: len(pkg) - node.level + 1] + [node.module])
            for a in node.names:
                out.add(f"{base}.{a.name}" if is_module(f"{base}.{a.name}") else base)
    return {m for m in out if m.split(".")[0] in OURS and is_module(m)}


def sources() -> list[Path]:
    return sorted(f for layer in OURS for f in (REPO_ROOT / layer).rglob("*.py"))


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layers_import_only_what_design_allows(layer):
    files = sorted((REPO_ROOT / layer).rglob("*.py"))
    assert files, f"no sources under {layer}/"
    broken = {f.relative_to(REPO_ROOT).as_posix(): sorted(imports(f) & FORBIDDEN[layer])
              for f in files}
    assert not {f: bad for f, bad in broken.items() if bad}


def test_only_the_twin_backend_adapts_the_twin():
    users = [f.name for f in (REPO_ROOT / "robots").rglob("*.py") if "twin" in imports(f)]
    assert users == ["twin_backend.py"]


def test_the_scan_sees_lazy_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("def g():\n    from stack.errors import UserError\n    import torch.nn\n")
    assert imports(f) == {"stack", "torch"}


def room(module: str) -> str:
    return module.split(".")[1] if module.count(".") else ""


def test_every_stack_room_has_a_floor_and_a_readme_line():
    rooms = {p.stem if p.is_file() else p.name for p in (REPO_ROOT / "stack").iterdir()
             if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert rooms == set(FLOOR), "a new room (or module at stack/'s top) needs its floor here"
    readme = (REPO_ROOT / "stack" / "README.md").read_text()
    folders = {r for r in rooms if (REPO_ROOT / "stack" / r).is_dir()}
    assert not {r for r in folders if f"`{r}/`" not in readme}, "every room in stack/README.md"


def test_stack_top_level_is_the_cli_and_small_shared_modules():
    top = {p.name for p in (REPO_ROOT / "stack").glob("*.py")}
    assert top <= {"__init__.py", "cli.py", "errors.py", "paths.py"}


def test_rooms_import_only_rooms_below():
    upward = []
    for f in sorted((REPO_ROOT / "stack").rglob("*.py")):
        mine = room(module_name(f))
        for m in imported_modules(f):
            other = room(m)
            if m.startswith("stack.") and other != mine and FLOOR[other] >= FLOOR[mine]:
                upward.append(f"{module_name(f)} -> {m}")
    assert not upward


def test_no_import_circle_anywhere():
    graph = {module_name(f): imported_modules(f) for f in sources()}
    circles = [c for c in strongly_connected(graph) if len(c) > 1]
    assert not circles


def test_the_circle_check_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert [sorted(c) for c in strongly_connected(graph) if len(c) > 1] == [["a", "b", "c"]]


def strongly_connected(graph: dict[str, set[str]]) -> list[set[str]]:
    """Tarjan's strongly connected components, iteratively (deep import chains)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.add(w)
                    if w == node:
                        break
                out.append(comp)
    return out
