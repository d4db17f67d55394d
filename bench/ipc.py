"""The planning competitions' instances the general-planner benchmark runs on: a fixed set,
extracted from a checkout of the ``potassco/pddl-instances`` repository (not shipped here: the
instances come from the competitions, under their own terms).

    .venv/bin/python -m bench.ipc GIT_DIR [--out out/ipc] [--instances 5]

``GIT_DIR``: the repository's git directory (a bare clone will do: files are read with
``git show``). Each domain lands in ``OUT/<name>/``: ``domain.pddl`` (or ``domain-N.pddl``
where the competition gave each instance its own) and ``instance-N.pddl`` for N = 1..5.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

# name -> folder in the repository: the STRIPS and action-cost tracks (sequential, optimal
# variant where the competition had one; the typed STRIPS variant before 2008)
DOMAINS = {
    "gripper98": "ipc-1998/domains/gripper-round-1-strips",
    "logistics98": "ipc-1998/domains/logistics-round-1-strips",
    "grid98": "ipc-1998/domains/grid-round-2-strips",
    "mprime98": "ipc-1998/domains/mystery-prime-round-1-strips",
    "movie98": "ipc-1998/domains/movie-round-1-strips",
    "blocks00": "ipc-2000/domains/blocks-strips-typed",
    "miconic00": "ipc-2000/domains/elevator-strips-simple-typed",
    "freecell00": "ipc-2000/domains/freecell-strips-typed",
    "logistics00": "ipc-2000/domains/logistics-strips-typed",
    "depots02": "ipc-2002/domains/depots-strips-automatic",
    "driverlog02": "ipc-2002/domains/driverlog-strips-automatic",
    "rovers02": "ipc-2002/domains/rovers-strips-automatic",
    "satellite02": "ipc-2002/domains/satellite-strips-automatic",
    "zenotravel02": "ipc-2002/domains/zenotravel-strips-automatic",
    "psr-small04": "ipc-2004/domains/psr-small-strips",
    "pathways06": "ipc-2006/domains/pathways-propositional-strips",
    "tpp06": "ipc-2006/domains/tpp-propositional-strips",
    "trucks06": "ipc-2006/domains/trucks-propositional-strips",
    "storage06": "ipc-2006/domains/storage-propositional",
    "elevators08": "ipc-2008/domains/elevator-sequential-optimal-strips",
    "parcprinter08": "ipc-2008/domains/parc-printer-sequential-optimal-strips",
    "pegsol08": "ipc-2008/domains/peg-solitaire-sequential-optimal-strips",
    "scanalyzer08": "ipc-2008/domains/scanalyzer-3d-sequential-optimal-strips",
    "sokoban08": "ipc-2008/domains/sokoban-sequential-optimal-strips",
    "transport08": "ipc-2008/domains/transport-sequential-optimal-strips",
    "woodworking08": "ipc-2008/domains/woodworking-sequential-optimal-strips",
    "openstacks08": "ipc-2008/domains/openstacks-sequential-optimal-strips",
    "barman11": "ipc-2011/domains/barman-sequential-optimal",
    "floortile11": "ipc-2011/domains/floor-tile-sequential-optimal",
    "nomystery11": "ipc-2011/domains/no-mystery-sequential-optimal",
    "parking11": "ipc-2011/domains/parking-sequential-optimal",
    "tidybot11": "ipc-2011/domains/tidybot-sequential-optimal",
    "visitall11": "ipc-2011/domains/visit-all-sequential-optimal",
    "childsnack14": "ipc-2014/domains/child-snack-sequential-optimal",
    "hiking14": "ipc-2014/domains/hiking-sequential-optimal",
}


def _show(git_dir: Path, path: str) -> str | None:
    r = subprocess.run(["git", "--git-dir", str(git_dir), "show", f"HEAD:{path}"], capture_output=True, text=True,
                       check=False)
    return r.stdout if r.returncode == 0 else None


def extract(git_dir: Path, out: Path, instances: int = 5) -> list[Path]:
    """Writes the fixed set into ``out``; the domain folders written. RuntimeError naming a file
    that is missing from the repository."""
    written = []
    for name, folder in DOMAINS.items():
        target = out / name
        target.mkdir(parents=True, exist_ok=True)
        shared = _show(git_dir, f"{folder}/domain.pddl")
        for n in range(1, instances + 1):
            problem = _show(git_dir, f"{folder}/instances/instance-{n}.pddl")
            if problem is None:
                raise RuntimeError(f"{git_dir}: no {folder}/instances/instance-{n}.pddl")
            (target / f"instance-{n}.pddl").write_text(problem, encoding="utf-8")
            if shared is None:
                own = _show(git_dir, f"{folder}/domains/domain-{n}.pddl")
                if own is None:
                    raise RuntimeError(f"{git_dir}: neither {folder}/domain.pddl nor {folder}/domains/domain-{n}.pddl")
                (target / f"domain-{n}.pddl").write_text(own, encoding="utf-8")
        if shared is not None:
            (target / "domain.pddl").write_text(shared, encoding="utf-8")
        written.append(target)
    return written


def domain_of(folder: Path, n: int) -> Path:
    """The domain file of instance ``n`` in an extracted folder."""
    own = folder / f"domain-{n}.pddl"
    return own if own.exists() else folder / "domain.pddl"


def main(argv: list[str] | None = None) -> int:
    """Extracts the fixed set."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("git_dir", type=Path, help="the git directory of a potassco/pddl-instances checkout")
    ap.add_argument("--out", type=Path, default=Path("out/ipc"), help="where the instances go (default out/ipc)")
    ap.add_argument("--instances", type=int, default=5, help="the first N instances of each domain (default 5)")
    args = ap.parse_args(argv)
    try:
        folders = extract(args.git_dir, args.out, args.instances)
    except RuntimeError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"{len(folders)} domains x {args.instances} instances in {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
