"""Benchmark: how far a push aimed off a box's centre turns the chain behind it (PyBullet).

Why ``planner.look_again`` is there: the arm pushes a row's front object at the x the world model
believes; an estimate off by a few millimetres puts the fingers off the face's centre, the box
turns, and the boxes behind it slide sideways, hidden, out of the pose margin.

A row of the paper's simulated shelf (2 x 5 boxes, 6 cm) holds one box in its front slot; the
arm pushes the front box one depth back with its aim ``--errors`` mm to the side and places a new
box in front, three times (the chain grows to four). Printed per aim error: each box's sideways
offset from the row's centre at the end, front to back (mm; the place puts a box within 0.2 mm).

    .venv/bin/python -m bench.bench_push_aim [--errors 0,3,4,5,6,-4,-5,-6] [--pushes 3]
"""

from __future__ import annotations

import argparse
import platform

from bench.stats import run_main
from syrepoe.services.arm.worlds import ArmConfig
from syrepoe.services.arm.worlds.pybullet import PyBulletArm
from syrepoe.shared.messages import ArmCommand
from syrepoe.shared.shelves import grid_shelf


def chain_after_pushes(error: float, pushes: int) -> list[float]:
    """The boxes' sideways offsets from row 0's centre (m), front to back, after ``pushes`` pushes
    aimed ``error`` m to the side, each followed by a place in front."""
    shelf = grid_shelf(2, 5)
    x, d = shelf.row_centre(0), shelf.object_type.depth
    arm = PyBulletArm(ArmConfig(shelf, None, 1, world="pybullet", objects=((x, d / 2),)))
    try:
        for k in range(pushes):
            push = arm.start_push(ArmCommand(k + 1, "push", row=0, x=x + error, y=d / 2, distance=d))
            while push.step() is not None:
                pass
            push.finish(False)
            arm.pass_time(1.0)
            arm.place(0)
        row = sorted((oy, ox) for ox, oy in arm.ground_truth().objects if abs(ox - x) < shelf.row_pitch / 2)
    finally:
        arm.close()
    return [ox - x for _, ox in row]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--errors", default="0,3,4,5,6,-4,-5,-6", help="aim errors, mm, comma-separated")
    ap.add_argument("--pushes", type=int, default=3, help="pushes (and places) per run (default 3)")
    args = ap.parse_args()
    errors = [float(e) for e in args.errors.split(",")]
    print(f"# {args.pushes} pushes aimed off the front box's centre, a place after each; PyBullet; "
          f"{platform.machine()}, Python {platform.python_version()}")
    print("| aim error (mm) | boxes' sideways offsets, front to back (mm) | largest (mm) |")
    print("|---|---|---|")
    for e in errors:
        offsets = chain_after_pushes(e / 1000.0, args.pushes)
        print(f"| {e:+g} | {' / '.join(f'{1000 * o:+.1f}' for o in offsets)} | "
              f"{max((abs(1000 * o) for o in offsets), default=0.0):.1f} |", flush=True)


if __name__ == "__main__":
    raise SystemExit(run_main(main))
