"""A store's planogram (CSV, one line per shelf) to the knowledge base (Turtle, the ontology).

Columns, in any order after a header line (metres, radians): shelf, aisle, x, y, z,
theta, width, depth, height, rows, objects_per_row, inter_row_distance, product, gtin,
product_width, product_depth, product_height. Other columns are ignored. Each line gives a
Shelf individual (its pose, aisle, height, capacity = rows x objects per row, inter-row
distance) and its product, an ObjectType named by its GTIN; products with one GTIN on several
shelves are one individual and must agree. The rows and objects per row must be what the
shelf's width and depth hold (as every service derives them: ShelfSpec). The knowledge
base is then checked against the SHACL shapes of ontology/shapes.ttl (pyshacl). Every
error names the CSV line and column.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from syrepoe.shared.messages import MessageError, ObjectType, ShelfSpec
from syrepoe.shared.shelves import ONTOLOGY_DIR, ONTOLOGY_FILE

if TYPE_CHECKING:
    from rdflib import Graph

SHAPES_FILE = ONTOLOGY_DIR / "shapes.ttl"
STORE_EXTENT = 1e6  # m: how far from the store's origin a shelf may stand (1000 km: a bound, not a store)
COLUMNS = ("shelf", "aisle", "x", "y", "z", "theta", "width", "depth", "height", "rows", "objects_per_row",
           "inter_row_distance", "product", "gtin", "product_width", "product_depth", "product_height")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")  # a shelf name: a key expression chunk and an IRI name


class PlanogramError(ValueError):
    """A planogram that cannot be imported; the message names the file, line and column."""


@dataclass(frozen=True)
class PlanogramShelf:
    """One line of the planogram, checked."""

    line: int
    spec: ShelfSpec
    aisle: str
    height: float
    product: str
    gtin: str


@dataclass(frozen=True)
class _Fields:
    """The cells of one planogram line, read as what they should be (PlanogramError naming the
    line and the column if not)."""

    path: Path
    line: int
    row: list[str]
    at: dict[str, int]

    def cell(self, column: str) -> str:
        return self.row[self.at[column]].strip()

    def where(self, column: str) -> str:
        return f"{self.path}:{self.line}, column {column}"

    def number(self, column: str, least: str = "> 0") -> float:
        """The column's number; ``least``: "> 0", ">= 0" or "" (any finite number)."""
        text = self.cell(column)
        try:
            v = float(text)
        except ValueError:
            raise PlanogramError(f"{self.where(column)}: expected a number, got {text!r}") from None
        if not math.isfinite(v) or (least == "> 0" and v <= 0) or (least == ">= 0" and v < 0):
            bound = f" {least}" if least else ""
            raise PlanogramError(f"{self.where(column)}: expected a finite number{bound}, got {text}")
        return v

    def count(self, column: str) -> int:
        """The column's whole number, at least 1."""
        text = self.cell(column)
        try:
            v = int(text)
        except ValueError:
            raise PlanogramError(f"{self.where(column)}: expected a whole number, got {text!r}") from None
        if v < 1:
            raise PlanogramError(f"{self.where(column)}: expected at least 1, got {v}")
        return v


def read_planogram(path: Path) -> list[PlanogramShelf]:
    """The shelves of the planogram at ``path``; PlanogramError at the first bad line."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise PlanogramError(f"{path}: cannot read it as a UTF-8 text file ({e})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise PlanogramError(f"{path}: empty (expected a header line with the columns {', '.join(COLUMNS)})")
    header = [h.strip() for h in rows[0]]
    if missing := [c for c in COLUMNS if c not in header]:
        raise PlanogramError(f"{path}:1: the header lacks the column{'s' if len(missing) > 1 else ''} "
                             f"{', '.join(missing)}")
    if dup := sorted({h for h in header if header.count(h) > 1 and h in COLUMNS}):
        raise PlanogramError(f"{path}:1: the column {dup[0]} appears twice")
    at = {c: header.index(c) for c in COLUMNS}
    shelves: list[PlanogramShelf] = []
    names: dict[str, int] = {}
    products: dict[str, tuple[int, ObjectType, str]] = {}
    for number, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) < len(header):
            raise PlanogramError(f"{path}:{number}: {len(row)} fields, the header has {len(header)}")

        f = _Fields(path, number, row, at)
        cell, where, number_of, count_of = f.cell, f.where, f.number, f.count
        name = cell("shelf")
        if not _NAME.match(name):
            raise PlanogramError(f"{where('shelf')}: {name!r} is not a shelf name (a letter, then letters, digits "
                                 f"or _)")
        if name in names:
            raise PlanogramError(f"{where('shelf')}: shelf {name} is on line {names[name]} already")
        names[name] = number
        x, y, z = (number_of(c, least="") for c in ("x", "y", "z"))
        for column, v in (("x", x), ("y", y), ("z", z)):
            if abs(v) > STORE_EXTENT:
                raise PlanogramError(f"{where(column)}: expected metres within +-{STORE_EXTENT:g} of the store's "
                                     f"origin, got {v:g}")
        theta = number_of("theta", least="")
        if not -math.pi <= theta <= math.pi:
            raise PlanogramError(f"{where('theta')}: expected radians in [-pi, pi], got {theta}")
        gtin = cell("gtin")
        if not gtin.isdigit() or len(gtin) not in (8, 12, 13, 14):
            raise PlanogramError(f"{where('gtin')}: a GTIN has 8, 12, 13 or 14 digits, got {gtin!r}")
        product = cell("product") or gtin
        try:
            kind = ObjectType(width=number_of("product_width"), depth=number_of("product_depth"),
                              height=number_of("product_height"), name=f"product_{gtin}")
        except MessageError as e:
            raise PlanogramError(f"{where('product_width')}: {e}") from None
        if gtin in products and products[gtin][1] != kind:
            first_line, first = products[gtin][0], products[gtin][1]
            column = next(c for c, a, b in (("product_width", kind.width, first.width),
                                            ("product_depth", kind.depth, first.depth),
                                            ("product_height", kind.height, first.height)) if a != b)
            raise PlanogramError(f"{where(column)}: product {gtin} is {getattr(first, column[8:]):g} m on line "
                                 f"{first_line}, {getattr(kind, column[8:]):g} m here (a GTIN is one product)")
        products.setdefault(gtin, (number, kind, product))
        rows_, per_row = count_of("rows"), count_of("objects_per_row")
        height = number_of("height")
        if kind.height > height:
            raise PlanogramError(f"{where('product_height')}: the product ({kind.height} m) is taller than the "
                                 f"shelf ({height} m)")
        width, depth = number_of("width"), number_of("depth")
        gap = number_of("inter_row_distance", least=">= 0")
        try:
            fit_rows, fit_per_row = ShelfSpec.geometry(width, depth, kind, gap)
        except ValueError as e:  # a shelf too large to count (a width of 1e308 m)
            raise PlanogramError(f"{where('width')}: {e}") from None
        if fit_rows != rows_:
            raise PlanogramError(f"{where('rows')}: a shelf {width} m wide holds {fit_rows} rows of "
                                 f"{kind.width} m products {gap} m apart, the line says {rows_}")
        if fit_per_row != per_row:
            raise PlanogramError(f"{where('objects_per_row')}: a shelf {depth} m deep holds {fit_per_row} "
                                 f"products {kind.depth} m deep in a row, the line says {per_row}")
        try:
            spec = ShelfSpec(width=width, depth=depth, capacity=rows_ * per_row, inter_row_distance=gap,
                             object_type=kind, name=name, location=(x, y, z, theta))
        except (MessageError, ValueError) as e:
            raise PlanogramError(f"{where('width')}: {e}") from None
        shelves.append(PlanogramShelf(number, spec, cell("aisle"), height, product, gtin))
    if not shelves:
        raise PlanogramError(f"{path}: no shelf (only the header line)")
    return shelves


def knowledge_base(shelves: list[PlanogramShelf], label: str = "a store") -> Graph:
    """The knowledge base of ``shelves``: the ontology's individuals (as a snapshot writes a shelf,
    :func:`syrepoe.shared.ontology.shelf_graph`), with the planogram's aisle, shelf height and product."""
    from rdflib import OWL, RDF, RDFS, Graph, Literal, URIRef

    from syrepoe.shared.ontology import KB, SYR, exact_double, shelf_graph

    g = Graph()
    g.bind("", KB)
    g.bind("syr", SYR)
    g.bind("owl", OWL)
    ontology = URIRef(str(KB).rstrip("#"))
    g.add((ontology, RDF.type, OWL.Ontology))
    g.add((ontology, RDFS.label, Literal(f"SyRePOE knowledge base: {label}")))
    g.add((ontology, OWL.imports, URIRef(str(SYR).rstrip("#"))))
    for s in shelves:
        shelf = shelf_graph(g, s.spec, currently_worked=False)
        product = KB[s.spec.object_type.name]
        if (product, SYR.hasGTIN, None) not in g:  # a product on several shelves: named by its first line
            g.add((product, RDFS.label, Literal(s.product)))
            g.add((product, SYR.hasGTIN, Literal(s.gtin)))
        g.add((shelf, RDFS.label, Literal(f"{s.spec.name} (aisle {s.aisle}: {s.spec.rows} rows x "
                                          f"{s.spec.row_capacity} {s.product})")))
        g.add((shelf, SYR.inAisle, Literal(s.aisle)))
        g.add((shelf, SYR.hasHeight, exact_double(s.height)))
    return g


def check_shapes(kb: Graph, lines: dict[str, int] | None = None, source: str = "the knowledge base") -> None:
    """Validates ``kb`` (with the ontology) against ``ontology/shapes.ttl``; PlanogramError listing
    what is wrong, with the planogram's line of each shelf where ``lines`` (shelf name -> line)
    knows it."""
    import pyshacl
    from rdflib import Graph
    from rdflib.namespace import SH

    from syrepoe.shared.ontology import KB

    shapes = Graph().parse(SHAPES_FILE)
    data = Graph().parse(ONTOLOGY_FILE)
    for triple in kb:
        data.add(triple)
    conforms, report, _ = pyshacl.validate(data, shacl_graph=shapes, inference="none", advanced=True)
    if conforms:
        return
    assert isinstance(report, Graph)
    problems = []
    for result in report.subjects(SH.resultMessage, None):
        focus = report.value(result, SH.focusNode)
        message = report.value(result, SH.resultMessage)
        path = report.value(result, SH.resultPath)
        name = str(focus).removeprefix(str(KB))
        line = (lines or {}).get(name.removesuffix("_pose"))
        where = f"line {line}" if line is not None else name
        problems.append(f"{where}: {name}{'' if path is None else ' ' + str(path).rsplit('#', 1)[-1]}: {message}")
    raise PlanogramError(f"{source} does not conform to {SHAPES_FILE.name}: " + "; ".join(sorted(problems)))


def import_planogram(csv_path: Path, out: Path) -> list[PlanogramShelf]:
    """Reads the planogram, writes its knowledge base to ``out`` (Turtle) once it conforms to the
    shapes; the shelves."""
    shelves = read_planogram(csv_path)
    kb = knowledge_base(shelves, label=f"the store of {csv_path.name}")
    check_shapes(kb, {s.spec.name: s.line for s in shelves}, str(csv_path))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(f"# Imported by `syrepoe store import {csv_path.name}`: {len(shelves)} shelves.\n"
                   + kb.serialize(format="turtle"), encoding="utf-8")
    tmp.replace(out)
    return shelves
