"""The architecture's rules, over every import in the project's code (module level and in
functions): dependencies point one way, and the import graph has no cycle.

- ``shared/`` is the ground: it imports nothing of ``services/``, ``planning/`` or the launcher.
- ``planning/`` is a general planner: it imports only itself.
- a service imports only ``shared/``, ``planning/`` and its own package, never another service.
- the launcher (``syrepoe/``) stands on all of them; nothing imports it.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("shared", "services", "planning", "syrepoe")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(module: str) -> bool:
    base = ROOT.joinpath(*module.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists()


def _imports(path: Path) -> set[str]:
    """The project modules ``path`` imports (``from a import b`` is a.b where b is a module)."""
    here = _module(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([base] if base else [])])
            for a in node.names:
                out.add(f"{base}.{a.name}" if _exists(f"{base}.{a.name}") else base)
    return {m for m in out if m.split(".")[0] in PACKAGES and _exists(m)}


GRAPH = {_module(p): _imports(p) for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _allowed(importer: str, imported: str) -> bool:
    top = importer.split(".")[0]
    target = imported.split(".")[0]
    if top == "shared":
        return target == "shared"
    if top == "planning":
        return target == "planning"
    if top == "services":
        own = ".".join(importer.split(".")[:2])
        return target in ("shared", "planning") or imported == own or imported.startswith(own + ".")
    return top == "syrepoe"


def test_the_graph_covers_every_package() -> None:
    assert {m.split(".")[0] for m in GRAPH} == set(PACKAGES)
    assert "services.arm.worlds.pybullet.arm" in GRAPH["services.arm.worlds.pybullet"]


@pytest.mark.parametrize("package", PACKAGES)
def test_dependencies_point_one_way(package: str) -> None:
    wrong = sorted(f"{a} imports {b}" for a, deps in GRAPH.items() if a.split(".")[0] == package
                   for b in deps if not _allowed(a, b))
    assert not wrong, "imports against the direction rule:\n" + "\n".join(wrong)


def test_the_import_graph_has_no_cycle() -> None:
    state: dict[str, int] = {}  # 1: on the path, 2: done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(GRAPH.get(m, ())):
            if state.get(n) == 1:
                return [*path[path.index(n):], n]
            if n not in state and (cycle := visit(n)):
                return cycle
        path.pop()
        state[m] = 2
        return None

    for m in sorted(GRAPH):
        if m not in state:
            cycle = visit(m)
            assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_rule_would_catch_an_arrow_the_wrong_way() -> None:
    # the checker itself: each of these is refused
    assert not _allowed("shared.node", "services.arm.service")
    assert not _allowed("shared.bus", "syrepoe.launch")
    assert not _allowed("planning.search", "shared.messages")
    assert not _allowed("services.arm.service", "services.reasoner.world_model")
    assert not _allowed("services.arm.service", "syrepoe.cli")
    assert _allowed("services.planner.service", "planning.solver") and _allowed("syrepoe.cli", "services.arm")


def test_a_service_loads_rerun_only_to_record() -> None:
    # rerun costs ~0.4 s of every process's start: a run without a recording must not pay it
    import subprocess
    import sys

    code = ("import sys, services.haptics.service, services.perception.service, services.reasoner.service, "
            "services.planner.service, services.arm.service, syrepoe.launch; "
            "print('rerun' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
