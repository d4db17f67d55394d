"""The architecture's rules, over every import in the project's code (module level and in
functions): dependencies point one way, and the import graph has no cycle.

- ``shared/`` is the ground: it imports nothing of ``services/``, ``planning/`` or the launcher.
- ``planning/`` is a general planner: it imports only itself.
- a service imports only ``shared/``, ``planning/`` and its own package, never another service.
- the launcher (``syrepoe/``) stands on all of them; nothing imports it.

Installed, the three folders are ``syrepoe.shared``, ``syrepoe.services`` and ``syrepoe.planning``
(links in ``syrepoe/``): no code anywhere imports them by their bare names, which would load a
second copy of every module (and of every message class).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("shared", "services", "planning")  # folders at the root, installed as syrepoe.<folder>
PACKAGES = (*LAYERS, "syrepoe")


def _layer(module: str) -> str:
    """The layer a module belongs to: ``syrepoe.shared.bus`` -> shared; ``syrepoe.cli`` -> syrepoe."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "syrepoe" and parts[1] in LAYERS else parts[0]


def _file(module: str) -> Path:
    """Where a module's source is (syrepoe.shared.x: shared/x.py; the links of syrepoe/ point there)."""
    parts = module.split(".")
    if len(parts) > 1 and parts[1] in LAYERS:
        parts = parts[1:]
    return ROOT.joinpath(*parts)


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    parts = parts[:-1] if parts[-1] == "__init__" else parts
    return ".".join(parts if parts[0] == "syrepoe" else ["syrepoe", *parts])


def _exists(module: str) -> bool:
    base = _file(module)
    return module.split(".")[0] == "syrepoe" and (base.with_suffix(".py").exists() or (base / "__init__.py").exists())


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
    return {m for m in out if _exists(m)}


def _sources(pkg: str) -> list[Path]:
    return sorted(p for p in (ROOT / pkg).rglob("*.py"))  # rglob does not follow syrepoe/'s links


GRAPH = {_module(p): _imports(p) for pkg in PACKAGES for p in _sources(pkg)}


def _allowed(importer: str, imported: str) -> bool:
    top, target = _layer(importer), _layer(imported)
    if top == "shared":
        return target == "shared"
    if top == "planning":
        return target == "planning"
    if top == "services":
        own = ".".join(importer.split(".")[:3])
        return target in ("shared", "planning") or imported == own or imported.startswith(own + ".")
    return top == "syrepoe"


def test_the_graph_covers_every_package() -> None:
    assert {_layer(m) for m in GRAPH} == set(PACKAGES)
    assert "syrepoe.services.arm.worlds.pybullet.arm" in GRAPH["syrepoe.services.arm.worlds.pybullet"]


@pytest.mark.parametrize("package", PACKAGES)
def test_dependencies_point_one_way(package: str) -> None:
    wrong = sorted(f"{a} imports {b}" for a, deps in GRAPH.items() if _layer(a) == package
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
    assert not _allowed("syrepoe.shared.node", "syrepoe.services.arm.service")
    assert not _allowed("syrepoe.shared.bus", "syrepoe.processes")
    assert not _allowed("syrepoe.planning.search", "syrepoe.shared.messages")
    assert not _allowed("syrepoe.services.arm.service", "syrepoe.services.reasoner.world_model")
    assert not _allowed("syrepoe.services.arm.service", "syrepoe.cli")
    assert _allowed("syrepoe.services.planner.service", "syrepoe.planning.solver")
    assert _allowed("syrepoe.cli", "syrepoe.services.arm")


def test_a_service_loads_rerun_only_to_record() -> None:
    # rerun costs ~0.4 s of every process's start: a run without a recording must not pay it
    import subprocess
    import sys

    code = ("import sys, syrepoe.services.haptics.service, syrepoe.services.perception.service, "
            "syrepoe.services.reasoner.service, syrepoe.services.planner.service, syrepoe.services.arm.service, "
            "syrepoe.episode, syrepoe.up, syrepoe.store; "
            "print('rerun' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


BARE = re.compile(r"^\s*(?:from|import)\s+(?:shared|services|planning)\b", re.M)


def test_nothing_imports_the_bare_folder_names() -> None:
    # `import shared` would be another module than syrepoe.shared: two Keys, two message classes
    where = [str(p.relative_to(ROOT)) for d in (*PACKAGES, "tests", "bench", "scripts") for p in _sources(d)
             if BARE.search(p.read_text(encoding="utf-8"))]
    assert not where, "imports of shared/services/planning by their bare names: " + ", ".join(where)
    assert BARE.search("from shared.keys import Keys") and not BARE.search("from syrepoe.shared.keys import Keys")
