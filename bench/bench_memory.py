"""Benchmark: saving and loading a shelf's world model as the store grows.

The store of :mod:`syrepoe.services.reasoner.memory` (Oxigraph on disk) is filled with N shelves' world
models (copies of the paper's stocked real shelf, 6 objects with their detections, renamed
shelf_0000 ...), then one shelf's model is saved (replaced) and loaded back, each timed
(median of --repeats), and each shipped SPARQL query run over the whole store.

    .venv/bin/python -m bench.bench_memory [--shelves 100,1000] [--repeats 21]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import tempfile
import time
from pathlib import Path

from rdflib import URIRef

from bench.stats import run_main
from syrepoe.services.reasoner.memory import SAVED_AT, WorldModelStore
from syrepoe.services.reasoner.replay import replay
from syrepoe.services.reasoner.snapshot import export_graph
from syrepoe.shared.ontology import KB

ROOT = Path(__file__).resolve().parents[1]


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def main(argv: list[str] | None = None) -> int:
    """Prints one line per store size."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shelves", default="100,1000", help="store sizes, comma-separated")
    ap.add_argument("--repeats", type=int, default=21, help="timed saves and loads per size")
    args = ap.parse_args(argv)
    r = replay((ROOT / "examples" / "real_robot_partly_full.jsonl").read_text().splitlines())
    assert r.model is not None
    model = r.model
    template = list(export_graph(model))
    print(f"# {platform.node()}, Python {platform.python_version()}; a model: {len(template)} triples")
    for n in (int(x) for x in args.shelves.split(",")):
        with tempfile.TemporaryDirectory() as tmp:
            store = WorldModelStore(Path(tmp) / "db")
            t0 = time.perf_counter()
            for k in range(n):
                name = URIRef(KB[f"shelf_{k:04d}"])
                iri = store.graph_iri(f"shelf_{k:04d}")
                g = store._ds.graph(iri)
                for s, p, o in template:
                    g.add((name if s == KB["real_shelf"] else s, p, name if o == KB["real_shelf"] else o))
                g.add((iri, SAVED_AT, URIRef(KB["t0"])))
            store._ds.commit()
            fill = time.perf_counter() - t0
            saves, loads = [], []
            for i in range(args.repeats):
                t1 = time.perf_counter()
                store.save(model, t=float(i))
                t2 = time.perf_counter()
                loaded = store.load(model.shelf.name)
                t3 = time.perf_counter()
                assert loaded is not None
                model = loaded  # the one live model of this process
                saves.append(t2 - t1)
                loads.append(t3 - t2)
            queries = {}
            for q, kw in (("not_full", {}), ("inferred_only", {}), ("older_than", {"before": 5.0})):
                t4 = time.perf_counter()
                rows = store.query(q, **kw)
                queries[q] = (time.perf_counter() - t4, len(rows))
            store.close()
            print(f"{n + 1} shelves (filled in {fill:.1f} s, {_size(Path(tmp) / 'db') / 1e6:.1f} MB on disk): "
                  f"save {1000 * statistics.median(saves):.1f} ms, load {1000 * statistics.median(loads):.1f} ms "
                  f"(median of {args.repeats}); queries: " + ", ".join(
                      f"{q} {1000 * t:.0f} ms ({k} rows)" for q, (t, k) in queries.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
