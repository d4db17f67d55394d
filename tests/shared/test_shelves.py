"""The knowledge base's shelves, read once and then from the cache (without rdflib)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.shared.shelves import KNOWLEDGE_BASE_FILE, KnowledgeBaseError, cache_dir, knowledge_base_shelves

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def kb(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("SYREPOE_NO_CACHE", raising=False)
    return Path(shutil.copy(KNOWLEDGE_BASE_FILE, tmp_path / "kb.ttl"))


def test_the_cache_gives_what_the_file_says(kb: Path) -> None:
    first = knowledge_base_shelves(kb)
    (cached,) = cache_dir().glob("shelves-*.json")
    assert knowledge_base_shelves(kb) == first and {"real_shelf", "simulated_shelf"} <= set(first)
    cached.write_text("{not json", encoding="utf-8")  # a broken cache is read around, and mended
    assert knowledge_base_shelves(kb) == first
    assert knowledge_base_shelves(kb) == first and cached.read_text(encoding="utf-8").startswith("{\"")


def test_an_edited_knowledge_base_is_read_afresh(kb: Path) -> None:
    assert knowledge_base_shelves(kb)["real_shelf"].inter_row_distance == 0.08
    text = kb.read_text(encoding="utf-8")
    kb.write_text(text.replace('syr:hasInterRowDistance "0.08"', 'syr:hasInterRowDistance "0.075"'), encoding="utf-8")
    assert knowledge_base_shelves(kb)["real_shelf"].inter_row_distance == 0.075
    kb.write_text(text.replace("syr:hasCapacity", "syr:hasCapacityTypo"), encoding="utf-8")
    with pytest.raises(KnowledgeBaseError, match="hasCapacity"):
        knowledge_base_shelves(kb)  # the cache of the good file does not hide the bad one


def test_an_unwritable_cache_is_no_error(kb: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    (tmp_path / "file").write_text("", encoding="utf-8")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "file"))  # a file where the folder would be
    assert "real_shelf" in knowledge_base_shelves(kb)


def test_a_service_starts_without_rdflib_once_the_shelves_are_cached() -> None:
    knowledge_base_shelves()  # the cache of the shipped knowledge base
    code = ("import sys, syrepoe.services.haptics.service, syrepoe.services.perception.service, "
            "syrepoe.services.planner.service, syrepoe.services.arm.service, syrepoe.episode, syrepoe.store; "
            "from syrepoe.shared.shelves import grid_shelf; grid_shelf(2, 5); "
            "grid_shelf(5, 10); print('rdflib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
