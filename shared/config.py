"""The stack's configuration: every setting of every service, with its default, written once.

A setting is a field of one of the typed sections below (:class:`StackConfig`, msgspec
structs: a type with its bounds, a description, a default); the defaults are the thesis' where
it gives one. The same sections are

- a TOML file, ``--config FILE`` (``examples/stack.toml`` has every setting and its default;
  ``syrepoe config`` prints the effective configuration),
- ``--set SECTION.KEY=VALUE`` overrides (the value in TOML syntax; a bare word is a string),
- each service's own options, generated from its section (``syrepoe-reasoner --pose-margin``),

applied in that order, and checked by one validation (msgspec, with each field's bounds): a bad
value is an error that names the setting and where it came from. The launcher (``syrepoe
episode|up|store run``) checks the whole configuration before it starts anything and hands
every process the same file, so a fact several services need (the pose margin: the reasoner's
rules and the arm's customers; the effort sample rate: the arm's world and the haptic filter)
reaches each of them from one place.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, NamedTuple, get_args, get_origin, get_type_hints

import msgspec
from msgspec import Meta

# the bounds every number is checked against (NaN fails every comparison, so none gets through)
Positive = Annotated[float, Meta(gt=0.0, le=1e12)]
NonNegative = Annotated[float, Meta(ge=0.0, le=1e12)]
Share = Annotated[float, Meta(ge=0.0, le=1.0)]
Count = Annotated[int, Meta(ge=1, le=1 << 40)]
# the pose margin: a fraction of an object's width and depth, under 0.45 (two objects of one lane
# must not be "the same" at any distance; a customer's misplaced product must be off by more)
POSE_MARGIN_MAX = 0.45
MarginFraction = Annotated[float, Meta(gt=0.0, lt=POSE_MARGIN_MAX)]


class Section(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """A section of the configuration: each field a setting, its type with its bounds and, in
    ``Meta(description=...)``, what it is (its option's help); its value the default."""


class HapticsSettings(Section, frozen=True):
    """The haptic filter (thesis Sec. 4.3.2): a causal low-pass of the effort norm, a sample
    blocked when it is ``threshold`` above the mean of the last ``window``."""

    cutoff_hz: Annotated[Positive, Meta(description="the low-pass filter's cutoff, Hz (thesis: 4)")] = 4.0
    threshold: Annotated[Positive, Meta(description="Nm above the window's mean that make a sample blocked "
                                                    "(thesis: 2.0)")] = 2.0
    window: Annotated[Count, Meta(description="filtered samples in the window (thesis: 10)")] = 10


class ReasonerSettings(Section, frozen=True):
    """The world model's rules and what one event may hold."""

    pose_margin: Annotated[MarginFraction, Meta(
        description="the pose error margin, a fraction of the object's width and depth (thesis Sec. 3.3: 0.2); "
                    "the arm's customers put a product back further off a row's centre than this")] = 0.2
    vision_only: Annotated[bool, Meta(description="baseline: ignore the haptic result of pushes (no inference of "
                                                  "hidden objects)")] = False
    pose_filter: Annotated[Literal["kalman", "last"], Meta(
        description="how a seen pose updates a belief: kalman (thesis Sec. 5.2: a Gaussian per object, the seen "
                    "pose a measurement, association by Mahalanobis distance, a probability of existence) or "
                    "last (the paper's rule: the last seen pose replaces the stored one)")] = "kalman"
    sight_noise: Annotated[Annotated[float, Meta(gt=0.0, le=1000.0)], Meta(
        description="the filter's model of a seen pose's error: its standard deviation per axis, mm at 1 m from "
                    "the camera, growing with distance (perception's own; the simulated sensing model's "
                    "arm.pose_noise is added to it); across the shelf, and into it too unless sight_depth_noise "
                    "says otherwise")] = 4.0
    sight_depth_noise: Annotated[Annotated[float, Meta(ge=0.0, le=1000.0)], Meta(
        description="the same into the shelf (the camera's line of sight), mm at 1 m: a small marker's range "
                    "is less certain than its place across the image (perception's own error measured per m "
                    "of range, rms across / into: kinematic 0.9-1.2 / 2.3-2.9 mm, PyBullet 1.9-2.5 / 6.7-10.7 "
                    "mm, biased deep; 0: sight_noise)")] = 12.0
    push_noise: Annotated[Annotated[float, Meta(ge=0.0, le=1.0)], Meta(
        description="how much less certain a pushed object's pose becomes: the standard deviation added, as a "
                    "share of the distance pushed")] = 0.1
    place_noise: Annotated[Annotated[float, Meta(gt=0.0, le=100.0)], Meta(
        description="how well the arm's own actions say where an object is: the standard deviation per axis, mm, "
                    "of a placed object's pose and of a closed chain's objects about their slots (the arm's "
                    "precision, far better than one sighting's)")] = 2.0
    existence_threshold: Annotated[Annotated[float, Meta(gt=0.0, lt=1.0)], Meta(
        description="a belief whose probability of existence falls below this goes (kalman filter)")] = 0.2
    snapshot_every: Annotated[Count, Meta(description="events between two snapshots of the journal (bounds a "
                                                      "restart's replay)")] = 1000
    max_poses: Annotated[Count | None, Meta(description="the most poses one observation may hold (unset: 4 x the "
                                                        "shelf's capacity, at least 64)")] = None
    max_time: Annotated[Positive, Meta(description="the latest time an event may have, s (31 years)")] = 1e9
    max_line: Annotated[Count, Meta(description="the longest line of an event log that replay reads, "
                                                "bytes")] = 1 << 20

    @property
    def depth_noise(self) -> float:
        """The filter's model of a seen pose's error into the shelf, mm at 1 m (``sight_depth_noise``,
        or ``sight_noise`` when that is 0)."""
        return self.sight_depth_noise or self.sight_noise


class ArmSettings(Section, frozen=True):
    """The arm, its simulated world and the customers between two store visits."""

    world: Annotated[Literal["kinematic", "pybullet"], Meta(
        description="the world: kinematic (fast) or pybullet (a Franka Panda in PyBullet)")] = "kinematic"
    sample_rate_hz: Annotated[Positive, Meta(description="joint-effort samples per second: the world's step rate "
                                                         "during a push, and the haptic filter's rate")] = 240.0
    push_speed: Annotated[Positive, Meta(description="m/s of a push (the Panda pushed at 4 cm/s)")] = 0.04
    verdict_timeout: Annotated[Positive, Meta(description="s haptics may take for a verdict before the push is "
                                                          "stopped")] = 5.0
    customer_takes: Annotated[Share, Meta(description="between two store visits, customers take at least one "
                                                      "object and at most this share of the shelf's "
                                                      "capacity")] = 0.35
    customer_misplace: Annotated[Share, Meta(description="the chance that a customer who took one puts one back "
                                                         "off a row's centre")] = 0.35
    customer_interval: Annotated[NonNegative, Meta(description="simulated seconds between two visits to a "
                                                               "shelf")] = 3600.0
    pose_noise: Annotated[Annotated[float, Meta(ge=0.0, le=1000.0)], Meta(
        description="the sensing model: the standard deviation of a marker's pose error per axis, mm at 1 m from "
                    "the camera, growing with distance (0: the rendered image only; see docs/worlds.md for "
                    "realistic values)")] = 0.0
    miss_rate: Annotated[Share, Meta(description="the sensing model: the chance that a visible marker is left out "
                                                 "of an image")] = 0.0
    spurious_rate: Annotated[Share, Meta(description="the sensing model: the chance that an image holds a false "
                                                     "marker, at a plausible place")] = 0.0
    false_trigger_rate: Annotated[Share, Meta(description="the sensing model: the chance that a push's effort "
                                                          "signal shows a spike with nothing behind it")] = 0.0


class PlannerSettings(Section, frozen=True):
    """The bounds of an episode, and when to look again before acting."""

    max_actions: Annotated[Count, Meta(description="an episode (a store visit) fails after this many "
                                                   "actions")] = 200
    step_timeout: Annotated[Positive, Meta(description="s for an action's result and the observation after "
                                                       "it")] = 30.0
    recovery_timeout: Annotated[Positive, Meta(description="s a required service may be away (restarting) "
                                                           "before the episode fails")] = 60.0
    look_again: Annotated[Annotated[float, Meta(ge=0.0, le=1000.0)], Meta(
        description="a fresh image first (up to 14 times) when a place or push is about to hide or move a "
                    "row's front object (not one the arm placed itself) whose pose across the shelf is less "
                    "certain than this: its standard "
                    "deviation along x, mm (0: never; under reasoner.pose_filter kalman). In PyBullet a push "
                    "aimed 4 mm off leaves a chain straight, 6 mm off drifts it 11 mm: 1.5 mm puts 99 aims in "
                    "100 within 4 mm (2.5 mm, nine in ten, left 2 of 90 PyBullet 2x5 episodes under 8 mm of "
                    "pose noise with a hidden chain drifted out of the margin)")] = 1.5


class Ros2Settings(Section, frozen=True):
    """The ROS 2 bridge (``--ros2``): the stack's topics as a ROS 2 node on rmw_zenoh's wire format."""

    domain_id: Annotated[int, Meta(ge=0, le=232, description="the ROS 2 domain (ROS_DOMAIN_ID; 0-232: what "
                                                             "rmw implementations accept)")] = 0
    namespace: Annotated[str, Meta(pattern=r"^(/[A-Za-z][A-Za-z0-9_]*)*$", description=(
        "the node's namespace, e.g. /store/aisle3 (empty: /syrepoe/<robot>)"))] = ""
    node_name: Annotated[str, Meta(pattern=r"^[A-Za-z][A-Za-z0-9_]*$", description="the ROS 2 node's "
                                                                                   "name")] = "syrepoe_bridge"
    stock_timeout: Annotated[Positive, Meta(description="s a stock_shelf call waits for its episode (the "
                                                          "planner's answer) before it says it failed")] = 600.0
    distro: Annotated[Literal["jazzy", "kilted", "lyrical"], Meta(
        description="the ROS 2 distribution whose type hashes the keys carry (the types the bridge speaks "
                    "hash alike in the three)")] = "jazzy"


class StackConfig(msgspec.Struct, frozen=True, kw_only=True, forbid_unknown_fields=True):
    """Every section: ``[haptics]``, ``[reasoner]``, ``[arm]``, ``[planner]``, ``[ros2]``."""

    haptics: HapticsSettings = msgspec.field(default_factory=HapticsSettings)
    reasoner: ReasonerSettings = msgspec.field(default_factory=ReasonerSettings)
    arm: ArmSettings = msgspec.field(default_factory=ArmSettings)
    planner: PlannerSettings = msgspec.field(default_factory=PlannerSettings)
    ros2: Ros2Settings = msgspec.field(default_factory=Ros2Settings)


DEFAULTS = StackConfig()
SECTIONS: dict[str, type[Section]] = {name: type(getattr(DEFAULTS, name)) for name in StackConfig.__struct_fields__}


class Setting(NamedTuple):
    """One setting of a section: its name, default, what it is, and its type (with its bounds)."""

    name: str
    default: Any
    about: str
    hint: Any


@functools.cache
def settings_of(section: str) -> dict[str, Setting]:
    """The settings of a section, by name, in order (KeyError for an unknown section)."""
    cls = SECTIONS[section]
    hints = get_type_hints(cls, include_extras=True)
    defaults = {f.name: f.default for f in msgspec.structs.fields(cls)}
    return {name: Setting(name, defaults[name], _about(hints[name]), hints[name]) for name in cls.__struct_fields__}


class ConfigError(ValueError):
    """A configuration that cannot be: the message names the setting and where it came from."""


def fields_of(section: str, source: str = "") -> tuple[str, ...]:
    """The names of a section's settings; ConfigError for an unknown section (``source``: where it was named)."""
    if section not in SECTIONS:
        raise ConfigError(f"{source + ': ' if source else ''}no section [{section}]{_suggest(section, SECTIONS)}; "
                          f"the sections: {', '.join(SECTIONS)}")
    return SECTIONS[section].__struct_fields__  # the names only: no type hints to resolve at every start


def load(path: Path | None = None, sets: Sequence[str] = (),
         options: Mapping[str, Mapping[str, Any]] | None = None) -> StackConfig:
    """The configuration: the defaults, then the TOML file ``path``, then each ``--set``
    ``SECTION.KEY=VALUE``, then ``options`` (section -> key -> value, a service's own options);
    ConfigError naming the setting and its source when one is unknown or out of bounds."""
    data: dict[str, dict[str, Any]] = {}
    origin: dict[tuple[str, str], str] = {}

    def put(section: str, key: str, value: Any, source: str) -> None:
        known = fields_of(section, source)
        if key not in known:
            raise ConfigError(f"{source}: [{section}] has no setting {key!r}{_suggest(key, known)}; its settings: "
                              f"{', '.join(known)}")
        data.setdefault(section, {})[key] = value
        origin[section, key] = source

    if path is not None:
        for section, table in read_toml(path).items():
            if not isinstance(table, dict):
                raise ConfigError(f"{path}: {section} = ... is not a section: settings go under [section] headers")
            fields_of(section, str(path))
            for key, value in table.items():
                put(section, key, value, f"{path} [{section}]")
    for text in sets:
        section, key, value = parse_set(text)
        put(section, key, value, f"--set {text}")
    for section, values in (options or {}).items():
        for key, value in values.items():
            put(section, key, value, f"--{key.replace('_', '-')}")
    try:
        return msgspec.convert(data, StackConfig)
    except msgspec.ValidationError as e:
        raise ConfigError(_explain(e, origin)) from None


def read_toml(path: Path) -> dict[str, Any]:
    """A TOML file's tables; ConfigError naming the file and what is wrong (with its line)."""
    import tomllib  # here, not at the top: `syrepoe plan` starts without it

    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise ConfigError(f"--config {path}: cannot be read ({e.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"--config {path}: not TOML ({e})") from None


def parse_set(text: str) -> tuple[str, str, Any]:
    """``SECTION.KEY=VALUE`` as (section, key, value): the value in TOML syntax (``0.15``,
    ``true``, ``"pybullet"``), a bare word a string; ConfigError saying what form it takes."""
    import tomllib

    name, eq, raw = text.partition("=")
    section, dot, key = name.strip().partition(".")
    if not eq or not dot or not section or not key or not raw.strip():
        raise ConfigError(f"--set {text!r}: expected SECTION.KEY=VALUE, e.g. reasoner.pose_margin=0.15")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()  # a bare word: kinematic, pybullet
    return section, key, value


def to_toml(config: StackConfig = DEFAULTS, about: bool = True) -> str:
    """The configuration as TOML (every setting; one that is unset as a comment), with each
    setting's help as a comment above it if ``about``."""
    import textwrap

    lines: list[str] = []
    for section, cls in SECTIONS.items():
        values = getattr(config, section)
        if lines:
            lines.append("")
        if about and cls.__doc__:
            lines += [f"# {line.strip()}" for line in cls.__doc__.strip().splitlines()]
        lines.append(f"[{section}]")
        for f in settings_of(section).values():
            if about:
                lines += [f"# {line}" for line in textwrap.wrap(f.about, 96)]
            value = getattr(values, f.name)
            lines.append(f"# {f.name} = (unset)" if value is None else f"{f.name} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def write(config: StackConfig, path: Path) -> Path:
    """The configuration as a TOML file every process of a run reads (``--config``)."""
    path.write_text("# the effective configuration of this run, written by the launcher\n" + to_toml(config, False),
                    encoding="utf-8")
    return path


def flat(config: StackConfig) -> dict[str, Any]:
    """``section.key`` -> value, every setting (``syrepoe config --json``)."""
    return {f"{s}.{name}": getattr(getattr(config, s), name) for s, cls in SECTIONS.items()
            for name in cls.__struct_fields__}


# --- command-line options ---------------------------------------------------------------------------------

def add_config_options(ap: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--config FILE`` and ``--set SECTION.KEY=VALUE``."""
    ap.add_argument("--config", type=Path, metavar="FILE",
                    help="the stack's configuration (TOML; examples/stack.toml has every setting and its default)")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", dest="settings",
                    help="one setting, over the file's (e.g. --set reasoner.pose_margin=0.15); may be repeated")


def add_options(ap: argparse.ArgumentParser | argparse._ArgumentGroup, section: str,
                only: Iterable[str] | None = None) -> None:
    """One option per setting of ``section`` (or of ``only``), with its help and default:
    ``--pose-margin`` for ``reasoner.pose_margin``; a bool is a switch (``--vision-only``,
    ``--no-x`` for one that is on by default). Given, an option overrides the file and ``--set``."""
    wanted = set(only) if only is not None else None
    for f in settings_of(section).values():
        if wanted is not None and f.name not in wanted:
            continue
        default, about = f.default, f.about
        dest, flag = f"{section}.{f.name}", f"--{f.name.replace('_', '-')}"
        kind, choices = _scalar(f.hint)
        if kind is bool:
            if default:
                ap.add_argument(f"--no-{f.name.replace('_', '-')}", dest=dest, action="store_false",
                                default=argparse.SUPPRESS, help=f"not: {about}")
            else:
                ap.add_argument(flag, dest=dest, action="store_true", default=argparse.SUPPRESS, help=about)
            continue
        shown = "unset" if default is None else default
        ap.add_argument(flag, dest=dest, type=kind, choices=choices, default=argparse.SUPPRESS,
                        metavar=None if choices else f.name.split("_")[-1].upper(),
                        help=f"{about} (default {shown}; setting {section}.{f.name})")


def from_args(args: argparse.Namespace) -> StackConfig:
    """The configuration the parsed options give (:func:`add_config_options`, :func:`add_options`)."""
    options: dict[str, dict[str, Any]] = {}
    for dest, value in vars(args).items():
        section, dot, key = dest.partition(".")
        if dot and section in SECTIONS:
            options.setdefault(section, {})[key] = value
    return load(getattr(args, "config", None), getattr(args, "settings", None) or (), options)


def _about(hint: Any) -> str:
    """The description in a setting's ``Meta``."""
    return str(next(m.description for m in getattr(hint, "__metadata__", ()) if getattr(m, "description", None)))


def _scalar(hint: Any) -> tuple[type[Any], list[Any] | None]:
    """The argparse type (and choices) of a field's annotation."""
    if get_origin(hint) is Annotated:
        return _scalar(get_args(hint)[0])
    if get_origin(hint) is Literal:
        return str, list(get_args(hint))
    args = [a for a in get_args(hint) if a is not type(None)]
    if args:  # X | None
        return _scalar(args[0])
    return hint, None


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    if isinstance(value, int):
        return str(value)
    return json.dumps(value)


def _suggest(word: str, known: Iterable[str]) -> str:
    import difflib

    close = difflib.get_close_matches(word, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _explain(e: msgspec.ValidationError, origin: Mapping[tuple[str, str], str]) -> str:
    """msgspec's "Expected `float` < 0.45 - at `$.reasoner.pose_margin`" as "reasoner.pose_margin
    (from SOURCE): expected a float < 0.45"."""
    text = str(e)
    what, _, where = text.rpartition(" - at `$.")
    if not where:
        return text
    path = where.rstrip("`")
    section, _, key = path.partition(".")
    source = origin.get((section, key), "the defaults")
    return f"{path} (from {source}): {what[0].lower() + what[1:]}"
