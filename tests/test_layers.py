"""DESIGN.md section 2's import rules, read from the source: what each layer may import."""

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


def imports(path: Path) -> set[str]:
    """Top-level names of every absolute import in a file."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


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
