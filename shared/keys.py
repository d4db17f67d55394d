"""Every Zenoh key expression of syrepoe, in one place.

Keys are namespaced by robot and shelf, so that several robots and shelves share one
Zenoh network: ``syrepoe/<robot>/<shelf>/<service>/<topic>``.

| key (after syrepoe/<robot>/<shelf>/) | kind      | message            | from -> to             |
|--------------------------------------|-----------|--------------------|------------------------|
| arm/efforts                          | pub/sub   | JointEfforts       | arm -> haptics         |
| haptics/blocked                      | pub/sub   | BlockedEvent       | haptics -> arm         |
| <service>/stats                      | queryable | ServiceStats       | any service -> anyone  |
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
    def blocked(self) -> str:
        return f"{self.prefix}/haptics/blocked"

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
