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
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from syrepoe.shared.config import DEFAULTS, ConfigError, StackConfig, load
from syrepoe.shared.messages import CameraFrame, JointTrajectory, Observation, ReasonerState

if TYPE_CHECKING:
    from collections.abc import Callable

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
    from syrepoe.services.ros2.rmw_zenoh import fully_qualified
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

    def write(message: CameraFrame | JointTrajectory | Observation | ReasonerState) -> None:
        for topic, t, make in convert.bridged(message, shelf):  # what the bridge would have published
            if (ros := make()) is not None:
                bag.write(fully_qualified(namespace, topic), ros, _ns(t))

    arm = make_backend(config)
    try:
        for e in executed:
            carry_out(arm, e.command, ScriptedHaptics(HapticsHeard(list(e.heard), e.silent)), shelf)
            write(arm.frame(e.command.action_id))
            if (joints := arm.joints(e.command.action_id)) is not None:
                write(joints)
        _reasoner(log_dir / "reasoner.journal", settings, write)
    finally:
        arm.close()
        bag.close()
    return bag.counts


def _settings(log_dir: Path) -> StackConfig:
    path = log_dir / "stack.toml"
    return load(path) if path.exists() else DEFAULTS


def _reasoner(journal: Path, settings: StackConfig,
              write: Callable[[Observation | ReasonerState], None]) -> None:
    """The reasoner's events again, in order, under the run's filter (its replay, as ``syrepoe
    reasoner replay`` does it): each observation (``detections``) and the world model after every
    event (``world_model``, ``shelf_state``). ValueError naming the first line it could not apply."""
    from syrepoe.services.reasoner.replay import ReplayResult, replay_stream
    from syrepoe.services.reasoner.world_model import PoseFilter, use_pose_filter
    from syrepoe.shared.messages import ActionResult, ArmResult

    if not journal.exists():
        raise ValueError(f"{journal}: not there (the reasoner keeps its journal when started with --journal)")
    use_pose_filter(PoseFilter.of(settings))
    t = 0.0  # the episode's clock: the latest event's time

    def applied(result: ReplayResult, event: ArmResult | Observation | ActionResult) -> None:
        nonlocal t
        assert result.model is not None
        action = event.result if isinstance(event, ArmResult) else event
        if isinstance(action, Observation):
            write(action)
        if action is not None:
            t = action.t
        write(ReasonerState(result.applied, result.observed, result.model.state(), t=t))

    with journal.open("rb") as stream:
        done = replay_stream(stream, settings.reasoner.pose_margin, str(journal), each=applied)
    if done.errors:
        raise ValueError(f"{done.errors[0]} (the journal's events after it were applied)")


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
