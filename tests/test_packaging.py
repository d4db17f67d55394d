"""What an install gets: one package, ``syrepoe``, with its data; the version said once; the
licence, the changelog and how to cite the paper beside it."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import yaml

import syrepoe

ROOT = Path(__file__).resolve().parents[1]


def test_an_install_holds_one_package_with_its_data(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", str(ROOT),
                    "-w", str(tmp_path)], check=True, capture_output=True, cwd=tmp_path)
    wheel = next(tmp_path.glob("syrepoe-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"syrepoe", f"syrepoe-{syrepoe.__version__}.dist-info"}
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    assert sorted(p.name for p in site.iterdir() if not p.name.endswith(".dist-info")) == ["bin", "syrepoe"]
    assert not any((site / n).exists() for n in ("shared", "services", "planning"))
    # the installed copy runs on its own: the ontology, the rules, the queries and the PDDL inside it
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import syrepoe.shared.shelves as s, "
            "syrepoe.services.reasoner.world_model as w, syrepoe.services.planner.rows as r, "
            "syrepoe.services.reasoner as q; "
            "assert s.__file__.startswith(sys.argv[1]), s.__file__; "
            "assert s.ONTOLOGY_FILE.exists() and s.KNOWLEDGE_BASE_FILE.exists() and w.RULES.exists(); "
            "assert all(p.exists() for p in r.DOMAIN_FILES.values()) and q.QUERIES; "
            "print(len(s.knowledge_base_shelves()))")
    out = subprocess.run([sys.executable, "-c", code, str(site)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 2


def test_the_version_is_said_once() -> None:
    out = subprocess.run([sys.executable, "-m", "syrepoe.cli", "--version"], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == f"syrepoe {syrepoe.__version__}"
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["version"] == syrepoe.__version__ and citation["license"] == "MIT"
    assert citation["preferred-citation"]["title"].startswith("Symbolic reasoning about unseen objects")
    assert f"## {syrepoe.__version__}" in (ROOT / "CHANGELOG.md").read_text()
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
