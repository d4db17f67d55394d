"""Rerun recordings: what each service shows, and one merged recording per run.

Every service records into its own ``<service>.rrd`` with the run's recording id (so
the parts are one recording); the launcher merges them, with a blueprint that lays
the views out, into the file it reports. Timelines: ``episode_time`` (:data:`CLOCK`,
the episode's clock: simulated seconds in the simulated worlds) and ``action`` (the
action id) on everything, so that every view scrubs together; ``sample`` too for the
effort signal. Each service stamps what it logs with :func:`at`.

Entities: ``camera/*`` (perception: the image, the markers found, each labelled with its
id), ``haptics/*`` (the effort signal, in Nm), ``world_model/*`` (the reasoner's model
from above, with a legend and the rows' counts), ``log`` (the planner's decisions, the
arm's results, warnings for blocked and failed actions), ``plan`` (the whole plan of
each decision), ``scene/*`` (PyBullet: the scene in 3D, and the reasoner's model in it).
A store run puts each shelf's under ``shelves/<name>/``, and stamps the ``episode``
timeline (every visit in turn) and the ``visit`` one (the shelf's own visits: 0, 1, ...) too.
"""

from __future__ import annotations

import argparse
import functools
import logging
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from syrepoe.shared.messages import (
    ARCHETYPES,
    Archetype,
    EpisodeReset,
    Shown,
    ShownArchetype,
    ShownEnd,
    ShownSeries,
    TimeColumn,
    TimePoint,
)

if TYPE_CHECKING:  # rerun costs ~0.5 s to import: only the recorder loads it (and a service writing its own part)
    import rerun as rr
    import rerun.blueprint as rrb


APP_ID = "syrepoe"
CLOCK = "episode_time"
"""The episode's clock (a duration timeline, seconds): simulated time in the simulated worlds."""
VISIT = "visit"
"""At a store run: the visit's number among its shelf's visits (a sequence timeline: 0, 1, ...;
``episode`` counts every shelf's visits in turn)."""
# thesis colours (paper Fig. 4): fill green seen, blue inferred, yellow moved by an action
# and not seen since; border black manipulable or unknown, red not manipulable
FILL = {"sight": (60, 170, 75), "inference": (60, 110, 220), "action": (240, 200, 40)}
BORDER_FREE, BORDER_BLOCKED = (20, 20, 20), (220, 30, 30)
DETECTION_WORDS = {"sight": "seen", "inference": "inferred", "action": "moved"}
LEGEND = """**World model** (from above, the open front at the bottom), the thesis' colours:

- fill **green**: seen by the camera; **blue**: inferred (hidden behind a blocked push);
  **yellow**: moved by an action and not seen since
- border **red**: not manipulable (a push met resistance, or it stands in front of one
  that did); **black**: manipulable or not known
- each object: its number (`object_4`: 4), how it was last detected, and the marker it
  was last seen by (`m7`: the marker labelled m7 in the camera view); on a shelf of more
  than 3 rows its number only (select it for the rest)
- above each row: objects known / the row's capacity; `blocked` where its front
  object cannot be pushed; the shelf's state (done or not) above the shelf
- a store visit: **taken** (magenta) and **put back** (orange) mark what customers did since
  the last visit; a remembered object's label ends in what the visit's first image made of it
  (`confirmed` seen where it was, `revised` seen a little elsewhere, `kept` hidden and nothing
  says it was taken); a grey outline `dropped`: a remembered object the visit contradicted
- select an object: its id, manipulability, pose and its uncertainty, existence, marker, verdict

**Camera**: `m7` beside a marker found in the image (m0: the shelf's own marker).
**Effort plot** (6 s before the time cursor and 1 s after: its push, or the last one): grey the effort norm, blue the
filtered signal, red the threshold; a black triangle where a push starts, a red cross where the
filtered signal rose above the threshold (the push is blocked). The threshold follows the
signal's recent mean: a slow rise (a free push) never crosses it. Hover a line for its name.
**3D scene** (PyBullet): orange the Panda's links through its motions, brown the shelf, dark
wireframes the true objects, the model's objects solid in the colours above inside them, red
the current action's target.
"""


def top_down(depth: float, x: float, y: float) -> list[float]:
    """A point of the shelf's frame (x right, y into the shelf) in the world model's view from
    above, the open front at the bottom (the view's y grows downwards: towards the front)."""
    return [x, depth - y]


class _Archetypes:
    """Rerun's archetypes as the services show them, without loading Rerun's SDK (~0.5 s of every
    process's start): ``Rerun.Points2D(positions, radii=...)`` takes ``rr.Points2D``'s arguments
    and gives a :class:`~syrepoe.shared.messages.ShownArchetype`'s parts, which the recorder (or,
    for a part of compose's, the service itself: :func:`local_sink`) makes into the real one.
    Arguments are plain values (numpy arrays become lists); a level is a string (``"INFO"``), a
    media type too (``"text/markdown"``), a radius in UI points a negative number."""

    def __getattr__(self, name: str) -> Callable[..., Shows]:
        if name not in ARCHETYPES:
            raise AttributeError(f"Rerun.{name}: not an archetype the recorder makes (shared/messages.py, "
                                 "ARCHETYPES)")
        return functools.partial(Shows, name)


Rerun = _Archetypes()
"""``Rerun.<archetype>(...)``: see :class:`_Archetypes`."""


class Shows:
    """One archetype of :data:`Rerun`: its name and (plain) arguments."""

    __slots__ = ("archetype", "args", "kwargs")

    def __init__(self, archetype: Archetype, *args: Any, **kwargs: Any) -> None:
        self.archetype = archetype
        self.args = [_plain(a) for a in args]
        self.kwargs = {k: _plain(v) for k, v in kwargs.items()}


def ui_points(size: float) -> float:
    """A radius in the viewer's UI points rather than scene units (Rerun's ``Radius.ui_points``: a
    negative radius)."""
    return -abs(size)


def _plain(value: Any) -> Any:
    """``value`` as MessagePack can carry it: numpy arrays and scalars as lists and numbers."""
    if isinstance(value, (str, bytes, int, float, bool)) or value is None:
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if hasattr(value, "tolist"):  # a numpy array or scalar
        return value.tolist()
    raise TypeError(f"{type(value).__name__} cannot go into the recording (plain values, lists, numpy arrays)")


class Recording:
    """A service's recording: what it shows goes to ``send`` as :class:`~syrepoe.shared.messages.Shown`
    (the recorder's topic, or :func:`local_sink`). At a store run (:meth:`at_order`) it goes under the
    shelf's entity path, ``shelves/<name>/...``, so that one recording holds every shelf apart; and
    every time stamp (:func:`at`) carries the ``episode`` timeline too (a shelf visit's action ids
    start at 0 again)."""

    def __init__(self, send: Callable[[Shown], None], service: str = "service", instance: int = 0) -> None:
        self.send, self.service, self.instance = send, service, instance
        self.root = ""
        self.episode = 0
        self.visit: int | None = None  # a store visit's number (of its shelf's visits), else None
        self.times: dict[str, TimePoint] = {}
        self.ended = False

    def at_order(self, order: EpisodeReset) -> None:
        """From now on: the work order's episode, under its shelf's path at a store visit."""
        self.root = "" if order.store_shelf is None else f"{SHELVES}/{order.store_shelf}/"
        self.episode = order.episode
        self.visit = order.visit

    def _send(self, what: ShownArchetype | ShownSeries | ShownEnd) -> None:
        self.send(Shown(self.service, self.instance, what))

    def log(self, entity: str, what: Shows, *, static: bool = False) -> None:
        """Shows ``what`` at ``entity`` (under the shelf's path), at the times set last."""
        self._send(ShownArchetype(self.root + entity, what.archetype, what.args, what.kwargs,
                                  [] if static else list(self.times.values()), static))

    def set_time(self, timeline: str, *, sequence: int | None = None, duration: float | None = None) -> None:
        """Sets a timeline for what is shown next (as ``rr.RecordingStream.set_time``)."""
        self.times[timeline] = TimePoint(timeline, sequence=sequence, duration=duration)

    def series(self, entity: str, action_id: int, samples: Sequence[int], times: Sequence[float],
               values: Sequence[float]) -> None:
        """A scalar series in one go (Rerun's columns, not a log per value) at
        ``entity`` (under the shelf's path): ``values[i]`` at sample ``samples[i]``, at ``times[i]``
        on the episode's clock, of action ``action_id`` in the recording's episode."""
        n = len(values)
        visit = [] if self.visit is None else [TimeColumn(VISIT, sequence=[self.visit] * n)]
        self._send(ShownSeries(self.root + entity, [
            TimeColumn("episode", sequence=[self.episode] * n), TimeColumn("action", sequence=[action_id] * n),
            TimeColumn("sample", sequence=list(samples)), TimeColumn(CLOCK, duration=list(times)), *visit],
            [float(v) for v in values]))

    def flush(self) -> None:
        """Ends the recording (the recorder waits for this last message); once."""
        if not self.ended:
            self.ended = True
            self._send(ShownEnd())


def local_sink(stream: rr.RecordingStream) -> Callable[[Shown], None]:
    """What a :class:`Recording` shows, logged straight to ``stream`` (a part of compose's recording,
    written by the service itself; a test's file)."""
    def send(shown: Shown) -> None:
        try:
            apply(stream, shown)
        except ValueError as e:  # a bug of the view's, not a reason to stop the service
            logging.getLogger("syrepoe.recording").warning("%s", e)
        if isinstance(shown.what, ShownEnd):
            stream.flush()

    return send


def apply(stream: rr.RecordingStream, shown: Shown) -> None:
    """Logs what ``shown`` carries to ``stream``; ValueError saying what Rerun refused (and from whom).
    What Rerun only warns about (a bad component dropped) is refused too in its strict mode
    (``rr.set_strict_mode(True)``: the recorder's)."""
    what = shown.what
    try:
        _apply(stream, what)
    except Exception as e:  # Rerun's own checks raise many kinds: each is a refused message here
        entity = getattr(what, "entity", "?")
        raise ValueError(f"{shown.service}'s {type(what).__name__} at {entity}: Rerun refused it "
                         f"({type(e).__name__}: {e})") from None


def _apply(stream: rr.RecordingStream, what: ShownArchetype | ShownSeries | ShownEnd) -> None:
    import rerun as rr

    if isinstance(what, ShownArchetype):
        stream.reset_time()
        for t in what.times:
            if t.sequence is not None:
                stream.set_time(t.timeline, sequence=t.sequence)
            elif t.duration is not None:
                stream.set_time(t.timeline, duration=t.duration)
        stream.log(what.entity, getattr(rr, what.archetype)(*what.args, **what.kwargs), static=what.static)
    elif isinstance(what, ShownSeries):
        import numpy as np

        # durations as nanoseconds in one numpy step, rounded as set_time rounds one (a list is converted
        # value by value: a store run's effort series took the recorder ~2 s)
        rr.send_columns(what.entity, indexes=[
            rr.TimeColumn(c.timeline, sequence=c.sequence) if c.sequence is not None
            else rr.TimeColumn(c.timeline, duration=np.round(np.asarray(c.duration or [], dtype=np.float64) * 1e9)
                               .astype(np.int64).astype("timedelta64[ns]")) for c in what.indexes],
            columns=rr.Scalars.columns(scalars=np.asarray(what.scalars, dtype=np.float64)), recording=stream)


SHELVES = "shelves"
"""The entity path under which a store run's shelves each have theirs (``shelves/<name>/``)."""


def at(rec: Recording, action_id: int, t: float) -> None:
    """Stamps what ``rec`` logs next: action ``action_id``, at ``t`` on the episode's clock, in
    the recording's episode."""
    rec.set_time("episode", sequence=rec.episode)
    rec.set_time("action", sequence=action_id)
    rec.set_time(CLOCK, duration=t)
    if rec.visit is not None:
        rec.set_time(VISIT, sequence=rec.visit)


def add_args(ap: argparse.ArgumentParser) -> None:
    """The options every service takes to record."""
    ap.add_argument("--recorder", action="store_true",
                    help="send what this service shows to the run's recorder (syrepoe-recorder, which writes the "
                         "recording and streams it to a live viewer); how syrepoe episode and store run record")
    ap.add_argument("--recording-id", help="with --record-dir or --connect: Rerun recording id shared by the run's "
                                           "services")
    ap.add_argument("--record-dir", type=Path, help="write this service's own part (<service>.rrd) here, without a "
                                                    "recorder (syrepoe merge joins a folder of parts)")
    ap.add_argument("--connect", metavar="URL",
                    help="with --recording-id: also stream live to a Rerun viewer's gRPC server, e.g. "
                         "rerun+http://127.0.0.1:9876/proxy")


def stream_to(recording_id: str, path: Path | None, connect: str | None) -> rr.RecordingStream:
    """A stream of the run's recording ``recording_id`` to the file ``path`` (its folder made) and to
    the live viewer's gRPC server ``connect``, each if given."""
    import rerun as rr

    sinks: list[rr.FileSink | rr.GrpcSink] = []
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    if connect is not None:
        sinks.append(rr.GrpcSink(connect))
    stream = rr.RecordingStream(APP_ID, recording_id=recording_id)
    stream.set_sinks(*sinks)
    return stream


def part_path(folder: Path, service: str) -> Path:
    """The file of a service's part of the recording in ``folder``: ``<service>.rrd``, or after a
    restart ``<service>.<n>.rrd`` (the first free n): a restarted service must not overwrite what
    it recorded before."""
    path, n = folder / f"{service}.rrd", 1
    while path.exists():
        path, n = folder / f"{service}.{n}.rrd", n + 1
    return path


def store_blueprint(shelves: list[str], scene: bool = False) -> rrb.Blueprint:
    """A store run's blueprint: a tab per shelf with :func:`blueprint`'s views of it (under
    ``shelves/<name>/``)."""
    import rerun.blueprint as rrb

    tabs = [rrb.Horizontal(*_columns(scene, f"{SHELVES}/{name}/"), name=name) for name in shelves]
    # the episode's clock: a shelf's visit k begins at k hours (services/arm/service.py, visit_start), so
    # that each tab's views, the effort signal too, show that shelf's visits one after the other, and
    # the clock reads a visit's own time from 0 after its hour
    time_panel = rrb.TimePanel(state="expanded", timeline=CLOCK, play_state="following")
    return rrb.Blueprint(rrb.Tabs(*tabs), time_panel, rrb.BlueprintPanel(state="expanded"),
                         rrb.SelectionPanel(state="expanded"))


def blueprint(scene: bool = False) -> rrb.Blueprint:
    """Camera with the detected markers, the effort signal, the world model from above with its
    legend, the log and the plans; ``scene``: and the simulated scene in 3D (PyBullet), framed on
    the shelf and the Panda. It opens on the episode's clock at its end (following the newest
    data, which for a finished recording is its last action), with every panel shown."""
    import rerun.blueprint as rrb

    # "following" the newest data puts a finished recording's cursor at its end, still (the
    # blueprint has no field for the cursor itself)
    time_panel = rrb.TimePanel(state="expanded", timeline=CLOCK, play_state="following")
    return rrb.Blueprint(rrb.Horizontal(*_columns(scene)), time_panel, rrb.BlueprintPanel(state="expanded"),
                         rrb.SelectionPanel(state="expanded"))


# The effort plot's time range: the seconds before and after the time cursor that hold the last push
# or two (a free push of one depth is ~1.5 s of the episode's clock, a blocked one stops within ~0.5 s
# of its first contact; an action takes 2-4 s): the plot frames the pushes near the cursor, its y
# axis fitted to them, and an episode that ends with a place still shows its last push (at 1.5 s
# the plot was empty at the end of most episodes); and 1 s after it, so that a push the cursor stands
# on ends inside the plot (at 0.25 s a blocked push's spike ran up the plot's right edge).
EFFORT_BEFORE, EFFORT_AFTER = 6.0, 1.0


def _effort_window() -> rrb.VisibleTimeRange:
    import rerun.blueprint as rrb

    return rrb.VisibleTimeRange(CLOCK, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-EFFORT_BEFORE),
                                end=rrb.TimeRangeBoundary.cursor_relative(seconds=EFFORT_AFTER))


def _columns(scene: bool, root: str = "") -> list[rrb.Vertical]:
    """The views of one shelf, their entities under ``root``."""
    import rerun.blueprint as rrb
    from rerun.encodings import TimeRange

    plan = rrb.TextDocumentView(origin=f"{root}plan", name="the plan of the last decision")
    # the log without its entity column, and the action's number (a store's: the visit's too) for the clock's
    # (its cells were cut: "+95.683 33..."; a click on a line moves the time cursor there), so that a line's
    # text has the room
    columns_shown = rrb.TextLogColumns(
        timeline_columns=[*([rrb.encodings.TimelineColumn(VISIT)] if root else []),
                          rrb.encodings.TimelineColumn("action")],
        text_log_columns=[rrb.encodings.TextLogColumn("EntityPath", visible=False),
                          rrb.encodings.TextLogColumn("LogLevel"), rrb.encodings.TextLogColumn("Body")])
    log = rrb.TextLogView(origin=f"{root}log", name="decisions and results", columns=columns_shown)
    columns: list[rrb.Vertical] = [
        rrb.Vertical(rrb.Spatial2DView(origin=f"{root}camera", name="camera: markers found (m = marker id)"),
                     rrb.TimeSeriesView(origin=f"{root}haptics", name="joint effort (Nm): 6 s before the "
                                        "time cursor, 1 s after (colours: the legend)",
                                        plot_legend=rrb.PlotLegend(visible=False), time_ranges=_effort_window(),
                                        # the x axis the same window (else it ends at the last sample: the cursor)
                                        axis_x=rrb.archetypes.TimeAxis(view_range=TimeRange(
                                            start=rrb.TimeRangeBoundary.cursor_relative(seconds=-EFFORT_BEFORE),
                                            end=rrb.TimeRangeBoundary.cursor_relative(seconds=EFFORT_AFTER))))),
        rrb.Vertical(rrb.Spatial2DView(origin=f"{root}world_model", name="world model from above (front at the "
                                                                          "bottom)"),
                     rrb.TextDocumentView(origin=f"{root}world_model/legend", name="legend"),
                     row_shares=[5, 2]),  # the legend nearly whole (it scrolls), the model large
        rrb.Vertical(log, plan),
    ]
    if scene:
        columns[2] = rrb.Vertical(
            rrb.Spatial3DView(origin=f"{root}scene", name="simulated scene: the Panda, the shelf, the model's objects",
                              # from the front-left, above: the Panda's base (the origin) and the
                              # shelf (its front at x = 0.45, its floor at z = 0.3) both in view
                              eye_controls=rrb.EyeControls3D(position=(0.05, -1.0, 0.8),
                                                             look_target=(0.5, 0.0, 0.3), eye_up=(0.0, 0.0, 1.0))),
            log, plan, row_shares=[3, 2, 1])
    return columns


def merge(parts: list[Path], recording_id: str, out: Path, scene: bool = False,
          shelves: list[str] | None = None) -> Path:
    """Merges the services' parts and a blueprint into ``out`` (with the rerun CLI); ``shelves``:
    a store run's (its blueprint has a tab per shelf)."""
    import rerun as rr

    out.parent.mkdir(parents=True, exist_ok=True)
    bp_path = out.with_suffix(".blueprint.rrd")
    bp = rr.RecordingStream(APP_ID, recording_id=recording_id)
    bp.save(str(bp_path))
    bp.send_blueprint(blueprint(scene) if shelves is None else store_blueprint(shelves, scene))
    bp.flush()
    bp.disconnect()
    cli = Path(sys.executable).parent / "rerun"
    existing = [str(p) for p in parts if p.exists() and p.stat().st_size > 0]
    subprocess.run([str(cli), "rrd", "merge", *existing, str(bp_path), "-o", str(out)], check=True,
                   capture_output=True, start_new_session=True, timeout=120)
    bp_path.unlink(missing_ok=True)
    return out
