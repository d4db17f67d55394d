"""Every Zenoh key expression of syrepoe, in one place.

Keys are namespaced by robot and shelf, so that several robots and shelves share one
Zenoh network: ``syrepoe/<robot>/<shelf>/<service>/<topic>``.

| key (after syrepoe/<robot>/<shelf>/) | kind      | message            | from -> to             |
|--------------------------------------|-----------|--------------------|------------------------|
| arm/command                          | pub/sub   | ArmCommand         | planner -> arm         |
| arm/result                           | pub/sub   | ArmResult          | arm -> reasoner, planner |
| arm/camera                           | pub/sub   | CameraFrame        | arm -> perception      |
| arm/efforts                          | pub/sub   | JointEfforts       | arm -> haptics         |
| arm/efforts_batch                    | pub/sub   | JointEffortsBatch  | arm -> haptics (a push it can foresee) |
| arm/ground_truth                     | queryable | GroundTruth        | arm -> planner (report) |
| haptics/verdict                      | pub/sub   | HapticVerdict      | haptics -> arm (each sample) |
| haptics/verdicts                     | pub/sub   | HapticVerdicts     | haptics -> arm (per batch) |
| haptics/blocked                      | pub/sub   | BlockedEvent       | haptics -> anyone      |
| perception/observation               | pub/sub   | Observation        | perception -> reasoner |
| reasoner/state                       | queryable | ReasonerState      | reasoner -> planner    |
| <service>/stats                      | queryable | ServiceStats       | any service -> anyone  |
| arm/reset, reasoner/reset,           | queryable | EpisodeReset: the work order | planner -> arm, reasoner, |
| perception/reset, haptics/reset      |           | (echoed back when done) | perception, haptics    |
| alive/<service>                      | liveliness token   |           | each service           |

Who may do what is :data:`ACCESS`, one row per role: the services' nodes refuse a declaration
their row does not allow (:class:`shared.node.Node`), and the router's access control is made
from the same rows (:func:`shared.security.access_control`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

SERVICES = ("router", "perception", "haptics", "reasoner", "planner", "arm")
_NAME = re.compile(r"^[a-z0-9_-]+$")


@dataclass(frozen=True)
class Keys:
    """The keys of one robot at one shelf."""

    robot: str = "robot1"
    shelf: str = "shelf1"

    def __post_init__(self) -> None:
        for what, v in (("robot", self.robot), ("shelf", self.shelf)):
            if not _NAME.match(v):
                raise ValueError(f"{what} name {v!r} must be lower-case letters, digits, '_' or '-' "
                                 "(it is part of Zenoh key expressions)")

    @property
    def prefix(self) -> str:
        return f"syrepoe/{self.robot}/{self.shelf}"

    @property
    def efforts(self) -> str:
        return f"{self.prefix}/arm/efforts"

    @property
    def efforts_batch(self) -> str:
        return f"{self.prefix}/arm/efforts_batch"

    @property
    def verdicts(self) -> str:
        return f"{self.prefix}/haptics/verdicts"

    @property
    def blocked(self) -> str:
        return f"{self.prefix}/haptics/blocked"

    @property
    def verdict(self) -> str:
        return f"{self.prefix}/haptics/verdict"

    @property
    def command(self) -> str:
        return f"{self.prefix}/arm/command"

    @property
    def result(self) -> str:
        return f"{self.prefix}/arm/result"

    @property
    def camera(self) -> str:
        return f"{self.prefix}/arm/camera"

    @property
    def ground_truth(self) -> str:
        return f"{self.prefix}/arm/ground_truth"

    @property
    def observation(self) -> str:
        return f"{self.prefix}/perception/observation"

    @property
    def reasoner_state(self) -> str:
        return f"{self.prefix}/reasoner/state"

    def reset(self, service: str) -> str:
        return f"{self.prefix}/{_service(service)}/reset"

    def stats(self, service: str) -> str:
        return f"{self.prefix}/{_service(service)}/stats"

    def alive(self, service: str) -> str:
        return f"{self.prefix}/alive/{_service(service)}"

    @property
    def alive_all(self) -> str:
        return f"{self.prefix}/alive/*"


def _service(name: str) -> str:
    if name not in SERVICES:
        raise ValueError(f"unknown service {name!r}: expected one of {', '.join(SERVICES)}")
    return name


Use = Literal["publishes", "subscribes", "serves", "queries"]


@dataclass(frozen=True)
class Access:
    """What one role may do on its robot's keys, by topic (the key after
    ``syrepoe/<robot>/<shelf>/``; ``*`` is one segment, ``**`` any): publish, subscribe, serve
    queries (a queryable), send queries; declare its liveliness token; watch the others'.
    ``**`` may only end a pattern."""

    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    serves: tuple[str, ...] = ()
    queries: tuple[str, ...] = ()
    token: bool = True
    watches: bool = True

    def allows(self, use: Use, topic: str) -> bool:
        """Whether ``topic`` is one this role ``use``\\ s."""
        return any(_matches(pattern, topic) for pattern in getattr(self, use))

    def zenoh_rules(self, prefix: str, role: str) -> list[tuple[list[str], str, list[str]]]:
        """The rules of Zenoh's access control for this row on the keys under ``prefix``
        (``syrepoe/<robot>/*``), as (messages, flow, key expressions), the flow seen from the
        router: what the role sends in is ingress, what the router passes to it egress."""
        def full(topics: tuple[str, ...]) -> list[str]:
            return [f"{prefix}/{t}" for t in topics]

        rules: list[tuple[list[str], str, list[str]]] = []
        if self.publishes:  # a declared publisher sends only once it knows of a subscriber: tell it
            # of every subscription on its robot's keys (one on a wildcard such as .../** is not
            # "on" its key; knowing what its own robot listens to is no privilege)
            rules += [(["put"], "ingress", full(self.publishes)),
                      (["declare_subscriber"], "egress", [f"{prefix}/**"])]
        if self.subscribes:
            rules += [(["declare_subscriber"], "ingress", full(self.subscribes)),
                      (["put"], "egress", full(self.subscribes))]
        if self.serves:
            rules += [(["declare_queryable", "reply"], "ingress", full(self.serves)),
                      (["query"], "egress", full(self.serves))]
        if self.queries:
            rules += [(["query"], "ingress", full(self.queries)), (["reply"], "egress", full(self.queries)),
                      (["declare_queryable"], "egress", [f"{prefix}/**"])]
        if self.token:  # and to be told that someone watches it, and asked for it: a watcher's
            # history query waits for every token holder's reply (denied, it stalls the holder's link)
            token = [f"{prefix}/alive/{role}"]
            rules += [(["liveliness_token", "reply"], "ingress", token),
                      (["declare_liveliness_subscriber", "liveliness_query"], "egress", token)]
        if self.watches:
            rules += [(["declare_liveliness_subscriber", "liveliness_query"], "ingress", [f"{prefix}/alive/*"]),
                      (["liveliness_token", "reply"], "egress", [f"{prefix}/alive/*"])]
        return rules


# The one declaration of who may do what (the table at the top says why each key exists).
ACCESS: dict[str, Access] = {
    "arm": Access(publishes=("arm/result", "arm/camera", "arm/efforts", "arm/efforts_batch"),
                  subscribes=("arm/command", "haptics/verdict", "haptics/verdicts"),
                  serves=("arm/ground_truth", "arm/reset", "arm/stats")),
    "haptics": Access(publishes=("haptics/verdict", "haptics/verdicts", "haptics/blocked"),
                      subscribes=("arm/efforts", "arm/efforts_batch"), serves=("haptics/reset", "haptics/stats")),
    "perception": Access(publishes=("perception/observation",), subscribes=("arm/camera",),
                         serves=("perception/reset", "perception/stats")),
    "reasoner": Access(publishes=("reasoner/state",), subscribes=("arm/result", "perception/observation"),
                       serves=("reasoner/state", "reasoner/reset", "reasoner/stats")),
    "planner": Access(publishes=("arm/command",), subscribes=("reasoner/state", "arm/result"),
                      serves=("planner/stats",),
                      queries=("arm/ground_truth", "arm/reset", "reasoner/reset", "perception/reset",
                               "haptics/reset", "*/stats")),
    # a Rerun bridge, a dashboard: sees everything, commands nothing (no reset either: that is a query)
    "observer": Access(subscribes=("**",), queries=("reasoner/state", "arm/ground_truth", "*/stats"), token=False),
}


def _matches(pattern: str, topic: str) -> bool:
    """Zenoh's wildcards on ``/``-separated segments: ``*`` one segment, ``**`` (last) any number."""
    p, t = pattern.split("/"), topic.split("/")
    if p[-1] == "**":
        head = p[:-1]
        return len(t) >= len(head) and all(a in ("*", b) for a, b in zip(head, t, strict=False))
    return len(p) == len(t) and all(a in ("*", b) for a, b in zip(p, t, strict=True))
