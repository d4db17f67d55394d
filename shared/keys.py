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
| arm/reset, reasoner/reset            | queryable | EpisodeReset (echoed back when done) | planner -> arm, reasoner |
| alive/<service>                      | liveliness token   |           | each service           |
"""

from __future__ import annotations

import re
from dataclasses import dataclass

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
