"""A planogram (CSV) to the knowledge base: the example store, the shapes, and errors that name
the line and column."""

from __future__ import annotations

import csv
import io
import subprocess
import sys
from pathlib import Path

import pytest

from syrepoe.shared.planogram import PlanogramError, check_shapes, import_planogram, knowledge_base, read_planogram
from syrepoe.shared.shelves import KNOWLEDGE_BASE_FILE, knowledge_base_shelf, knowledge_base_shelves

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "store" / "planogram.csv"
EDGES = ROOT / "examples" / "store" / "edge_shelves.csv"


def test_the_example_store_imports_and_every_service_reads_its_shelves(tmp_path: Path,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SYREPOE_NO_CACHE", "1")
    out = tmp_path / "store.ttl"
    shelves = import_planogram(EXAMPLE, out)
    assert len(shelves) == 12 and len({s.aisle for s in shelves}) == 4
    read = knowledge_base_shelves(out)
    lines = {r["shelf"]: r for r in csv.DictReader(EXAMPLE.read_text().splitlines())}
    assert set(read) == set(lines)
    for name, spec in read.items():
        row = lines[name]
        assert (spec.rows, spec.row_capacity) == (int(row["rows"]), int(row["objects_per_row"]))
        assert spec.location == tuple(float(row[c]) for c in ("x", "y", "z", "theta"))
        assert spec.object_type.name == f"product_{row['gtin']}"
    for paper in ("real_shelf", "simulated_shelf"):  # the paper's two shelves, as the bundled knowledge base has them
        mine, bundled = read[paper], knowledge_base_shelf(paper)
        assert (mine.width, mine.depth, mine.capacity, mine.inter_row_distance, mine.location) == (
            bundled.width, bundled.depth, bundled.capacity, bundled.inter_row_distance, bundled.location)
        assert (mine.object_type.width, mine.object_type.depth) == (bundled.object_type.width,
                                                                    bundled.object_type.depth)


def test_the_bundled_knowledge_base_conforms_to_the_shapes() -> None:
    from rdflib import Graph

    check_shapes(Graph().parse(KNOWLEDGE_BASE_FILE))


def _edited(tmp_path: Path, line: int, column: str, value: str) -> Path:
    return _with_cells(tmp_path, EXAMPLE, (line, column, value))


def _with_cells(tmp_path: Path, source: Path, *cells: tuple[int, str, str]) -> Path:
    """``source`` with each (line, column, value) set, as ``tmp_path / source.name``."""
    rows = list(csv.reader(source.read_text().splitlines()))
    for line, column, value in cells:
        rows[line - 1][rows[0].index(column)] = value
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    path = tmp_path / source.name
    path.write_text(out.getvalue())
    return path


@pytest.mark.parametrize(("line", "column", "value", "message"), [
    (3, "width", "wide", "expected a number, got 'wide'"),
    (4, "depth", "-0.4", "expected a finite number > 0"),
    (5, "x", "nan", "expected a finite number, got nan"),
    (6, "theta", "4", "expected radians in [-pi, pi]"),
    (7, "rows", "5", "holds 3 rows of 0.22 m products 0.04 m apart, the line says 5"),
    (8, "objects_per_row", "9", "holds 4 products 0.08 m deep in a row, the line says 9"),
    (9, "rows", "0", "expected at least 1"),
    (10, "gtin", "12ab", "a GTIN has 8, 12, 13 or 14 digits"),
    (11, "product_height", "0.4", "taller than the shelf"),
    (12, "shelf", "real_shelf", "shelf real_shelf is on line 2 already"),
    (13, "shelf", "snacks nuts", "is not a shelf name"),
    (13, "gtin", "4012345000016", "product 4012345000016 is 0.07 m on line 2, 0.08 m here"),
    (3, "width", "1e308", "holds inf rows"),  # before: an OverflowError traceback
    (4, "x", "1e308", "expected metres within +-1e+06 of the store's origin"),  # before: accepted
    (5, "inter_row_distance", "-0.001", "expected a finite number >= 0, got -0.001"),  # rows overlapping by 1 mm
])
def test_errors_name_the_line_and_column(tmp_path: Path, line: int, column: str, value: str, message: str) -> None:
    with pytest.raises(PlanogramError) as e:
        read_planogram(_edited(tmp_path, line, column, value))
    named = "product_width" if column == "gtin" and "on line 2," in message else column
    where = f"planogram.csv:{line}, column {named}"
    assert where in str(e.value) and message in str(e.value), str(e.value)


def test_a_gtin_with_another_depth_is_reported_under_product_depth(tmp_path: Path) -> None:
    # line 13 the product of line 2 but 6 cm deep, not 7
    path = _with_cells(tmp_path, EXAMPLE, (13, "gtin", "4012345000016"), (13, "product_width", "0.07"),
                       (13, "product_height", "0.14"))
    with pytest.raises(PlanogramError, match=r"planogram\.csv:13, column product_depth: product 4012345000016 is "
                                             r"0\.07 m on line 2, 0\.06 m here"):
        read_planogram(path)


def test_a_row_exactly_one_product_wide_is_a_shelf(tmp_path: Path) -> None:
    """A one-row shelf as wide as its product (no inter-row gap fits beside it) holds one row,
    centred so that the product touches neither wall; narrower than the product is refused."""
    (shelf,) = read_planogram(EDGES)[-1:]
    assert shelf.spec.name == "edge_one_wide" and (shelf.spec.rows, shelf.spec.row_capacity) == (1, 3)
    assert shelf.spec.row_centre(0) == pytest.approx(shelf.spec.width / 2)
    path = _with_cells(tmp_path, EDGES, (9, "width", "0.069"))
    with pytest.raises(PlanogramError, match=r"edge_shelves\.csv:9, column width: .*width 0\.069 is less than one "
                                             r"product's width 0\.07"):
        read_planogram(path)


def test_header_problems_and_empty_files(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    text = EXAMPLE.read_text()
    path.write_text(text.replace(",gtin,", ",ean,", 1))
    with pytest.raises(PlanogramError, match=r"p\.csv:1: the header lacks the column gtin"):
        read_planogram(path)
    path.write_text(text.splitlines()[0] + "\n")
    with pytest.raises(PlanogramError, match="no shelf"):
        read_planogram(path)
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(PlanogramError, match="cannot read it as a UTF-8 text file"):
        read_planogram(path)
    # the columns in another order, and more columns, are fine
    rows = list(csv.reader(text.splitlines()))
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([[*reversed(r), "extra"] for r in rows])
    path.write_text(out.getvalue())
    assert [s.spec.name for s in read_planogram(path)] == [r[0] for r in rows[1:]]


def test_the_shapes_catch_a_knowledge_base_written_by_hand() -> None:
    from rdflib import Literal, Namespace, URIRef
    from rdflib.namespace import XSD

    kb = knowledge_base(read_planogram(EXAMPLE)[:2])
    syr, shelf = Namespace("https://w3id.org/syrepoe/ontology#"), URIRef("https://w3id.org/syrepoe/kb#real_shelf")
    kb.remove((shelf, syr.hasCapacity, None))
    kb.add((shelf, syr.hasCapacity, Literal(0, datatype=XSD.nonNegativeInteger)))
    kb.remove((shelf, syr.containsType, None))
    with pytest.raises(PlanogramError) as e:
        check_shapes(kb, {"real_shelf": 2})
    assert "line 2: real_shelf hasCapacity: one capacity, a whole number >= 1" in str(e.value)
    assert "line 2: real_shelf containsType: a shelf holds exactly one object type" in str(e.value)


def test_the_command_writes_nothing_when_the_planogram_is_wrong(tmp_path: Path) -> None:
    syrepoe = [str(Path(sys.executable).parent / "syrepoe"), "store", "import"]
    out = tmp_path / "kb.ttl"
    ok = subprocess.run([*syrepoe, str(EXAMPLE), "--out", str(out)], capture_output=True, text=True, check=False)
    assert ok.returncode == 0 and "12 shelves in 4 aisles" in ok.stdout and out.exists(), ok.stderr
    # accepted, since the kinematic world stocks them, but a shelf the Panda cannot reach is named
    warnings = ok.stderr.splitlines()
    assert f"warning: {EXAMPLE}:4: the dairy_yoghurt shelf (6 x 5) is out of the Panda's reach" in ok.stderr
    assert len(warnings) == 7 and all(w.startswith("warning: ") for w in warnings), ok.stderr  # no PyBullet banner
    assert "real_shelf" not in ok.stderr and "simulated_shelf" not in ok.stderr
    out.unlink()
    bad = subprocess.run([*syrepoe, str(_edited(tmp_path, 3, "rows", "7")), "--out", str(out)], capture_output=True,
                         text=True, check=False)
    assert bad.returncode == 1 and bad.stderr.startswith("error: ") and "planogram.csv:3, column rows" in bad.stderr
    assert not out.exists()


def test_numbers_read_back_exactly(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # rdflib writes doubles with six significant digits unless told otherwise (syrepoe.shared.ontology.exact_double)
    monkeypatch.setenv("SYREPOE_NO_CACHE", "1")
    out = tmp_path / "store.ttl"
    import_planogram(_edited(tmp_path, 2, "x", "0.123456789012"), out)
    assert knowledge_base_shelves(out)["real_shelf"].location == (0.123456789012, -0.15, 0.3, 0.0)
