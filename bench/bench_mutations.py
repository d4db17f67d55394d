"""Benchmark: hand mutations of what the documentation claims, each against the tests that name it.

Each mutant changes one line (a Prolog rule or a Python bound) so that a claim of the README or
docs/ no longer holds; the tests that should catch it are run, and the mutant is *killed* when
one of them fails. A survivor is a claim no test holds. Printed: a row per mutant, then the
figure per package (killed / mutants).

The mutations are made in place, one at a time, and undone after each (also on Ctrl-C); the
script refuses to start when a file it mutates has uncommitted changes. Run it alone (the
stack's processes load the rules from this tree). What the shared-memory mutant's processes
leave in /dev/shm is removed after it.

    .venv/bin/python -m bench.bench_mutations [--only SUBSTRING]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from bench.stats import ROOT, run_main


@dataclass(frozen=True)
class Mutant:
    """``old`` -> ``new`` in ``path`` (every occurrence); ``tests``: what should fail; ``claim``: what breaks."""

    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    claim: str

    @property
    def package(self) -> str:
        return self.path.split("/")[0] if not self.path.startswith("services/") else "/".join(self.path.split("/")[:2])


MUTANTS = (
    Mutant("services/reasoner/rules/inference.pl", "abs(Gap - N*D) =< 2*MY", "abs(Gap - N*D) =< MY",
           ("tests/reasoner/test_inference.py",), "a gap fits N objects within twice the margin (Eq. 9-10)"),
    Mutant("services/reasoner/rules/interference.pl",
           "( remove_object(O), assertz(visit_verdict(O, dropped, reached_into(F))) )",
           "( assertz(visit_verdict(O, dropped, reached_into(F))) )",
           ("tests/reasoner/test_interference.py",), "a dropped belief is gone from the model"),
    Mutant("services/reasoner/rules/observation.pl", "Threshold is min(1.0, 0.5 + F)", "Threshold is min(1.0, 0.5)",
           ("tests/reasoner/test_observation.py",), "an object is rejected when half its face plus the margin shows"),
    Mutant("services/reasoner/rules/observation.pl", "M2 =< 9.21", "M2 =< 1.0e9",
           ("tests/reasoner/test_pose_filter.py",), "a sighting beyond the 99% gate updates robustly (Huber)"),
    Mutant("services/reasoner/rules/effects.pl", "place_noise(S), VY1 is min(VY, S**2),", "VY1 = VY,",
           ("tests/reasoner/test_inference.py",), "a closed chain's depth is known as the arm's actions tell"),
    Mutant("services/reasoner/rules/shelf.pl", "abs(DX0) > MX + SX,", "abs(DX0) > MX,",
           ("tests/reasoner/test_shelf.py",), "a sideways push only when off by the margin plus its deviation"),
    Mutant("services/reasoner/rules/world_model.pl", "( Method == action -> place_noise(S), VX is S**2, VY = VX",
           "( Method == nothing -> place_noise(S), VX is S**2, VY = VX", ("tests/reasoner/test_pose_filter.py",),
           "a placed object is as certain as the arm (reasoner.place_noise)"),
    Mutant("shared/stack.py", 'queries=("reasoner/state", "arm/ground_truth", "*/stats", "*/config"),\n'
           "                  token=False)", 'queries=("reasoner/state", "arm/ground_truth", "*/reset", "*/stats", '
           '"*/config"),\n                  token=False)', ("tests/shared/test_security.py",),
           "the observer sees everything and commands nothing (no reset)"),
    Mutant("shared/bus.py", '    c.insert_json5("transport/unicast/open_timeout", "3000")\n    no_shared_memory(c)\n',
           '    c.insert_json5("transport/unicast/open_timeout", "3000")\n', ("tests/stack/test_episode.py",),
           "a run leaves nothing in /dev/shm"),
    Mutant("services/arm/worlds/customers.py", "math.floor(model.takes * shelf.capacity + 1e-9)",
           "round(model.takes * shelf.capacity)", ("tests/arm/test_customers.py",),
           "customers take at most 35% of the capacity"),
    Mutant("services/planner/policy.py", "if looks.get(front.id, 0) >= LOOKS_PER_OBJECT:",
           "if looks.get(front.id, 0) > LOOKS_PER_OBJECT:", ("tests/planner/test_policy.py",),
           "at most two fresh images per uncertain front object"),
    Mutant("services/planner/judge.py", "if abs(mx - tx) <= margin_x and abs(my - ty) <= margin_y)",
           "if abs(mx - tx) <= 2 * margin_x and abs(my - ty) <= 2 * margin_y)", ("tests/planner/test_judge.py",),
           "a model is exact only with every belief within the pose margin"),
    Mutant("planning/search.py", "expanded & 255 == 1", "expanded & 255 == 0", ("tests/planning/test_search.py",),
           "a deadline already passed ends a search at its first expansion"),
    Mutant("syrepoe/supervisor.py", "            killed.append(name)\n            print(",
           "            killed.append(name)\n            0 and print(", ("tests/stack/test_launch_failures.py",),
           "the launcher names a process it had to kill after the grace"),
)


def dirty(paths: set[str]) -> list[str]:
    """Those of ``paths`` with uncommitted changes."""
    out = subprocess.run(["git", "status", "--porcelain", "--", *sorted(paths)], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    return [line[3:] for line in out.splitlines()]


def killed(m: Mutant) -> tuple[bool, str]:
    """Applies ``m``, runs its tests, undoes it; whether a test failed, and pytest's last line."""
    path = ROOT / m.path
    source = path.read_text(encoding="utf-8")
    if m.old not in source:
        raise SystemExit(f"error: {m.path}: the line to mutate is not there any more ({m.old[:60]!r}): update MUTANTS")
    shm = Path("/dev/shm")
    before = set(shm.glob("*.zenoh"))
    try:
        path.write_text(source.replace(m.old, m.new), encoding="utf-8")
        p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *m.tests],
                           cwd=ROOT, capture_output=True, text=True, check=False)
    finally:
        path.write_text(source, encoding="utf-8")
        for left in set(shm.glob("*.zenoh")) - before:  # the shared-memory mutant's processes leave these
            left.unlink(missing_ok=True)
    last = (p.stdout.strip().splitlines() or ["(no output)"])[-1]
    return p.returncode != 0, last


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", default="", help="only the mutants whose file or claim contains this")
    args = ap.parse_args()
    chosen = [m for m in MUTANTS if args.only in m.path or args.only in m.claim]
    if changed := dirty({m.path for m in chosen}):
        raise SystemExit(f"error: uncommitted changes in {', '.join(changed)}: commit or stash them first "
                         "(the mutants are made in place)")
    print("| file | claim | mutant | tests |")
    print("|---|---|---|---|")
    tally: Counter[tuple[str, bool]] = Counter()
    for m in chosen:
        dead, last = killed(m)
        tally[(m.package, dead)] += 1
        print(f"| `{m.path}` | {m.claim} | {'killed' if dead else '**survived**'} | {last} |", flush=True)
    print()
    print("| package | killed / mutants |")
    print("|---|---|")
    for package in sorted({p for p, _ in tally}):
        print(f"| {package} | {tally[(package, True)]} / {tally[(package, True)] + tally[(package, False)]} |")


if __name__ == "__main__":
    raise SystemExit(run_main(main))
