"""Rerun recordings: what each service shows, and one merged recording per run.

Every service records into its own ``<service>.rrd`` with the run's recording id (so
the parts are one recording); the launcher merges them, with a blueprint that lays
the views out, into the file it reports. Timelines: ``action`` (the action id) for
everything, ``sample`` for the effort signal.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

APP_ID = "syrepoe"
# thesis colours (paper Fig. 4): fill green seen, blue inferred, yellow moved by an action
# and not seen since; border black manipulable or unknown, red not manipulable
FILL = {"sight": (60, 170, 75), "inference": (60, 110, 220), "action": (240, 200, 40)}
BORDER_FREE, BORDER_BLOCKED = (20, 20, 20), (220, 30, 30)


def add_args(ap: argparse.ArgumentParser) -> None:
    """The options every service takes to record."""
    ap.add_argument("--recording-id", help="Rerun recording id shared by the run's services")
    ap.add_argument("--record-dir", type=Path, help="where this service writes its part (<service>.rrd)")


def open_recording(service: str, args: argparse.Namespace) -> rr.RecordingStream | None:
    """The service's recording stream, or None when the run is not recorded."""
    if not args.recording_id or not args.record_dir:
        return None
    args.record_dir.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APP_ID, recording_id=args.recording_id)
    rec.save(str(args.record_dir / f"{service}.rrd"))
    return rec


def blueprint(scene: bool = False) -> rrb.Blueprint:
    """Camera with the detected markers, the world model from above, the effort signal, the
    log; ``scene``: and the simulated scene in 3D (PyBullet)."""
    columns: list[rrb.Vertical | rrb.Spatial3DView] = [
        rrb.Vertical(rrb.Spatial2DView(origin="camera", name="camera and detected markers"),
                     rrb.TimeSeriesView(origin="haptics", name="effort, filtered, threshold")),
        rrb.Vertical(rrb.Spatial2DView(origin="world_model", name="world model from above (front at the bottom)"),
                     rrb.TextLogView(origin="log", name="actions, results, plans")),
    ]
    if scene:
        columns.append(rrb.Spatial3DView(origin="scene", name="simulated scene (Panda, shelf, objects, target)"))
    return rrb.Blueprint(rrb.Horizontal(*columns), collapse_panels=True)


def merge(parts: list[Path], recording_id: str, out: Path, scene: bool = False) -> Path:
    """Merges the services' parts and a blueprint into ``out`` (with the rerun CLI)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    bp_path = out.with_suffix(".blueprint.rrd")
    bp = rr.RecordingStream(APP_ID, recording_id=recording_id)
    bp.save(str(bp_path))
    bp.send_blueprint(blueprint(scene))
    bp.flush()
    bp.disconnect()
    cli = Path(sys.executable).parent / "rerun"
    existing = [str(p) for p in parts if p.exists() and p.stat().st_size > 0]
    subprocess.run([str(cli), "rrd", "merge", *existing, str(bp_path), "-o", str(out)], check=True,
                   capture_output=True, start_new_session=True, timeout=120)
    bp_path.unlink(missing_ok=True)
    return out
