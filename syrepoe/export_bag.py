"""``syrepoe export-bag LOG_DIR --out DIR``: an episode as a rosbag2 (MCAP storage), with the
ROS 2 bridge's topics over the episode's time (``ros2 bag info``, ``ros2 bag play``, Foxglove).

The run's log folder holds what the episode did: the arm's journal (its world and every command
with the haptic verdicts it heard) and the reasoner's (every result and observation it applied,
in order). The arm's world is rebuilt and each command carried out again with the verdicts heard
then (a world is deterministic in its seed: the same images, poses and joints), the reasoner's
events applied again under the run's own settings (``stack.toml``), and every message the bridge
would have published (:mod:`syrepoe.services.ros2.convert`) written at its time. The journals keep
a run's last episode (an episode reset starts them afresh): that is the one exported; a reasoner's
journal compacted into a snapshot (every ``reasoner.snapshot_every`` events) gives the model from
its snapshot on.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from syrepoe.shared.config import DEFAULTS, ConfigError, StackConfig, load

if TYPE_CHECKING:
    from syrepoe.services.ros2.bag import BagWriter
    from syrepoe.shared.messages import ShelfSpec

SECONDS = 1_000_000_000  # ns


def _ns(t: float) -> int:
    return max(0, round(t * SECONDS))


def export(log_dir: Path, out: Path, robot: str = "robot1") -> dict[str, int]:
    """Writes the bag of ``log_dir``'s episode to ``out``; the messages per topic. ValueError
    saying what is missing or wrong (no journal, a journal with no world, a bag already there)."""
    from syrepoe.services.arm.journal import ArmJournal, HapticsHeard, ScriptedHaptics
    from syrepoe.services.arm.service import carry_out, world_config
    from syrepoe.services.arm.worlds import ArmConfig, make_backend
    from syrepoe.services.ros2 import convert
    from syrepoe.services.ros2.bag import BagWriter
    from syrepoe.services.ros2.service import Ros2Config

    if not log_dir.is_dir():
        raise ValueError(f"{log_dir}: no such folder (give a run's --log-dir, e.g. out/episode)")
    settings = _settings(log_dir)
    journal = log_dir / "arm.journal"
    if not journal.exists():
        raise ValueError(f"{journal}: not there (the arm keeps its journal when started with --journal, as "
                         "syrepoe episode and up start it)")
    reader = ArmJournal(journal)
    logged = reader.read()
    reader.close()  # read only: nothing is written
    if logged is None:
        raise ValueError(f"{journal}: no world in it to rebuild")
    start, executed = logged
    config = world_config(ArmConfig.of(settings, start.shelf, start.initial, start.seed), start)
    shelf = config.world_shelf()
    namespace = Ros2Config(settings.ros2, robot, shelf).namespace
    bag = BagWriter(out, settings.ros2.distro)
    arm = make_backend(config)
    try:
        for e in executed:
            carry_out(arm, e.command, ScriptedHaptics(HapticsHeard(list(e.heard), e.silent)), shelf)
            frame = arm.frame(e.command.action_id)
            t = _ns(frame.t)
            if (static := convert.shelf_transform(frame)) is not None:
                bag.write("/tf_static", static, t)
            if (moving := convert.camera_transform(frame)) is not None:
                bag.write("/tf", moving, t)
            bag.write(f"{namespace}/camera/image_raw", convert.image(frame), t)
            bag.write(f"{namespace}/camera/camera_info", convert.camera_info(frame), t)
            if (joints := arm.joints(e.command.action_id)) is not None:
                for state, at in zip(convert.joint_states(joints), joints.times, strict=True):
                    bag.write(f"{namespace}/joint_states", state, _ns(at))
        _reasoner(log_dir / "reasoner.journal", settings, shelf, namespace, bag)
    finally:
        arm.close()
        bag.close()
    return bag.counts


def _settings(log_dir: Path) -> StackConfig:
    path = log_dir / "stack.toml"
    return load(path) if path.exists() else DEFAULTS


def _reasoner(journal: Path, settings: StackConfig, shelf: ShelfSpec, namespace: str, bag: BagWriter) -> None:
    """The reasoner's events again, in order, under the run's filter: each observation's poses
    (``detections``) and the world model after every event (``world_model``, ``shelf_state``)."""
    from syrepoe.services.reasoner.replay import WorldModelSnapshot
    from syrepoe.services.reasoner.world_model import PoseFilter, WorldModel, use_pose_filter
    from syrepoe.services.ros2 import convert
    from syrepoe.shared.messages import ArmResult, Observation, ReasonerState, ShelfSpec, event_from_dict

    if not journal.exists():
        raise ValueError(f"{journal}: not there (the reasoner keeps its journal when started with --journal)")
    use_pose_filter(PoseFilter.of(settings))
    model: WorldModel | None = None
    applied = observed = -1
    t = 0.0
    for number, line in enumerate(journal.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        raw = json.loads(line)
        kind = raw.get("type") if isinstance(raw, dict) else None
        if kind == "shelf":
            model = WorldModel(ShelfSpec.from_dict(raw), settings.reasoner.pose_margin)
            continue
        if kind == "world_model":  # a compacted journal: the model as its snapshot has it, then on
            snapshot = WorldModelSnapshot.from_dict(raw)
            model = WorldModel(snapshot.shelf, settings.reasoner.pose_margin)
            model.restore(snapshot.facts, snapshot.t)
            applied, observed, t = snapshot.applied, snapshot.observed, snapshot.t or t
            continue
        if model is None:
            raise ValueError(f"{journal}:{number}: an event before any shelf: not a reasoner's journal")
        if kind == "arm_result":
            result = ArmResult.from_dict(raw)
            if result.result is not None:
                model.apply_action(result.result)
                t = result.result.t
            applied = result.action_id
        else:
            event = event_from_dict(raw)
            if not isinstance(event, Observation):
                continue
            model.observe(event)
            t = event.t
            observed = event.action_id if event.action_id is not None else observed
            bag.write(f"{namespace}/detections", convert.detections(event, shelf), _ns(t))
        state = ReasonerState(applied, observed, model.state(), t=t)
        bag.write(f"{namespace}/world_model", convert.world_model(state, shelf), _ns(t))
        bag.write(f"{namespace}/shelf_state", convert.shelf_state(state, shelf), _ns(t))


def run_export(args: argparse.Namespace) -> int:
    """The command: one line saying what was written, or what is wrong."""
    source: Path = args.source
    if source.suffix == ".rrd":
        print(f"error: {source}: a recording holds JPEG images and the model's views, not the episode's "
              "journals; give the run's log folder (its --log-dir) instead", file=sys.stderr)
        return 2
    try:
        counts = export(source, args.out, args.robot)
    except (ValueError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"{args.out}: {sum(counts.values())} messages on {len(counts)} topics ({', '.join(sorted(counts))})")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from syrepoe.shared.helptext import HelpFormatter, plain

    p = sub.add_parser("export-bag", help="an episode as a rosbag2 (MCAP) with the ROS 2 bridge's topics",
                       description=plain(__doc__), formatter_class=HelpFormatter)
    p.add_argument("source", type=Path, metavar="LOG_DIR", help="the run's log folder (--log-dir; e.g. out/episode)")
    p.add_argument("--out", type=Path, required=True, help="the bag's folder (made; it must not exist)")
    p.add_argument("--robot", default="robot1", help="the robot of the topics' namespace (default robot1)")
    p.set_defaults(func=run_export)
