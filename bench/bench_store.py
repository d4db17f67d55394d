"""Benchmark: store runs, with the stored world models and without.

For each seed, ``syrepoe store run`` over the store's shelves (the example store of
``examples/store/planogram.csv`` by default) twice: with the stored models (each revisit
starts from the shelf's model as the robot left it, reconciled with what it sees) and with
``--no-memory`` (each revisit from an empty model). The worlds are the same in both: the same
seed gives every shelf the same first world and the same customers, who act on the shelf as
the robot left it (full, after a successful visit). Printed per world mode: visits that ended
with the shelf full and the world model exact (every row's count right, every object known),
the sideways pushes executed and how many succeeded, the products customers put back off a
row's centre, the actions per revisit, and what became of the stored beliefs.

    .venv/bin/python -m bench.bench_store [--seeds 1,2,3] [--visits 5] [--world kinematic]
        [--shelves NAMES] [--out out/bench_store.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.stats import run_main
from syrepoe.shared.messages import RECONCILED_VERDICTS

ROOT = Path(__file__).resolve().parents[1]
PLANOGRAM = ROOT / "examples" / "store" / "planogram.csv"


def _run(kb: Path, seed: int, visits: int, world: str, shelves: str | None, memory: bool,
         log_dir: Path) -> tuple[list[dict[str, Any]], float]:
    cmd = [str(ROOT / ".venv/bin/syrepoe"), "store", "run", "--store", str(kb), "--visits", str(visits), "--seed",
           str(seed), "--world", world, "--json", "--no-record", "--log-dir", str(log_dir)]
    cmd += ["--shelves", shelves] if shelves else []
    cmd += [] if memory else ["--no-memory"]
    began = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, check=False)
    reports = [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]
    if not reports:
        raise RuntimeError(f"no report from {' '.join(cmd)}: {p.stderr.strip()[-500:]}")
    return reports, time.monotonic() - began


def exact(r: dict[str, Any]) -> bool:
    """The shelf is full and the world model says exactly what is on it."""
    return bool(r["success"] and r["model_exact"] and r["objects_known"] == r["objects_present"])


def _misplaced_left(customers: list[dict[str, Any]]) -> int:
    """The products put back off a row's centre that no later customer of the interval took again."""
    left = 0
    for i, c in enumerate(customers):
        if c["kind"] == "misplace" and not any(d["kind"] == "take" and (d["x"], d["y"]) == (c["x"], c["y"])
                                               for d in customers[i + 1:]):
            left += 1
    return left


def summary(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of one mode over its runs' reports."""
    revisits = [r for r in reports if r["visit"] > 0]
    sideways = [a for r in reports for a in r["actions"] if a["action"] == "push_sideways"]
    verdicts = {v: sum(r.get("reconciled", {}).get(v, 0) for r in revisits) for v in RECONCILED_VERDICTS}
    per_revisit = [len(r["actions"]) for r in revisits]
    return {
        "visits": len(reports),
        "full_and_exact": sum(exact(r) for r in reports),
        "sideways_pushes": len(sideways),
        "sideways_successful": sum(a["result"] == "success" for a in sideways),
        "misplaced_by_customers": sum(c["kind"] == "misplace" for r in revisits for c in r["customers"]),
        "misplaced_at_the_visit": sum(_misplaced_left(r["customers"]) for r in revisits),
        "taken_by_customers": sum(c["kind"] == "take" for r in revisits for c in r["customers"]),
        "revisits": len(revisits),
        "actions_per_revisit_mean": round(statistics.fmean(per_revisit), 2) if per_revisit else None,
        "actions_per_revisit_median": statistics.median(per_revisit) if per_revisit else None,
        "actions_revisits_total": sum(per_revisit),
        "actions_first_visits_total": sum(len(r["actions"]) for r in reports if r["visit"] == 0),
        "reconciled": verdicts,
        "failed": [f"{r['shelf']} visit {r['visit']}: {r['error'][:160]}" for r in reports if not exact(r)],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1,2,3", help="the runs' seeds, comma-separated")
    ap.add_argument("--visits", type=int, default=5, help="visits to every shelf per run")
    ap.add_argument("--world", choices=["kinematic", "pybullet"], default="kinematic",
                    help="the simulated world (default kinematic)")
    ap.add_argument("--shelves", help="only these shelves (default every shelf of the store)")
    ap.add_argument("--planogram", type=Path, default=PLANOGRAM, help="the store (a planogram CSV)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench_store.json", help="the figures as JSON")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    with tempfile.TemporaryDirectory(prefix="bench-store-") as tmp:
        kb = Path(tmp) / "kb.ttl"
        subprocess.run([str(ROOT / ".venv/bin/syrepoe"), "store", "import", str(args.planogram), "--out", str(kb)],
                       check=True, capture_output=True)
        runs: dict[str, list[dict[str, Any]]] = {"stored model": [], "empty model": []}
        seconds: dict[str, list[float]] = {"stored model": [], "empty model": []}
        for seed in seeds:
            for mode, memory in (("stored model", True), ("empty model", False)):
                reports, took = _run(kb, seed, args.visits, args.world, args.shelves, memory,
                                     Path(tmp) / f"{seed}-{memory}")
                runs[mode] += reports
                seconds[mode].append(round(took, 1))
                print(f"seed {seed}, {mode}: {sum(exact(r) for r in reports)}/{len(reports)} full and exact, "
                      f"{took:.1f} s", file=sys.stderr, flush=True)
    figures = {mode: {**summary(reports), "run_seconds": seconds[mode]} for mode, reports in runs.items()}
    out = {"command": " ".join(["python -m bench.bench_store", *(argv if argv is not None else sys.argv[1:])]),
           "machine": f"{platform.node()} {platform.machine()} python {platform.python_version()}",
           "date": time.strftime("%Y-%m-%d"), "world": args.world, "seeds": seeds, "visits": args.visits,
           "shelves": args.shelves or "all", "figures": figures}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print(f"| {args.world}, seeds {args.seeds}, {args.visits} visits | stored model | empty model |")
    print("|---|---|---|")
    rows = [("visits full and exact", lambda f: f"{f['full_and_exact']}/{f['visits']}"),
            ("sideways pushes (successful)", lambda f: f"{f['sideways_pushes']} ({f['sideways_successful']})"),
            ("products taken / put back off centre by customers (still off centre at the visit)",
             lambda f: f"{f['taken_by_customers']} / {f['misplaced_by_customers']} ({f['misplaced_at_the_visit']})"),
            ("actions per revisit: mean (median)",
             lambda f: f"{f['actions_per_revisit_mean']} ({f['actions_per_revisit_median']})"),
            ("actions: first visits / revisits, total",
             lambda f: f"{f['actions_first_visits_total']} / {f['actions_revisits_total']}"),
            ("stored beliefs: confirmed / revised / kept / dropped",
             lambda f: "/".join(str(f["reconciled"][v]) for v in RECONCILED_VERDICTS)),
            ("run wall time (s), per seed", lambda f: ", ".join(f"{s:g}" for s in f["run_seconds"]))]
    for name, cell in rows:
        print(f"| {name} | {cell(figures['stored model'])} | {cell(figures['empty model'])} |")
    for mode, f in figures.items():
        for line in f["failed"]:
            print(f"{mode}: not full and exact: {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run_main(main))
