"""Detecting a blocked push from joint efforts (thesis Sec. 4.3.2).

The thesis' event detection: a total effort signal from the joints, a 4 Hz low-pass
filter, and a threshold 2.0 Nm above the mean of the last 10 filtered samples; a
sample above the threshold means the push is blocked. The total effort here is the
norm of the joint efforts (square root of the sum of squares): on the plain sum of
squares the same threshold fires at the start of a free push (measured with the Panda in PyBullet: a free
push rises by at most 0.33 Nm in norm, a blocked one by 3.5-6.5 Nm).

The low-pass is a causal first-order filter (exponential smoothing with the 4 Hz
time constant), started at rest on the first sample so that switching it on is no
step. First order because it follows a rise sooner than a second-order Butterworth
at the same cutoff. What triggers: an arm pressing on against a blocked chain loads
its joints steadily; the filtered value then leads the mean of the last 10 samples
by its slope times the window's lag (5.5 samples), so at 240 Hz a load growing by
more than about 2 Nm / 23 ms = 90 Nm/s fires, while the small, slow changes of a
free push (a few tenths of a Nm) never do.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from syrepoe.shared.config import DEFAULTS, StackConfig


@dataclass(frozen=True)
class DetectorConfig:
    """The filter's settings; the defaults are the stack configuration's (the thesis')."""

    sample_rate_hz: float = DEFAULTS.arm.sample_rate_hz
    cutoff_hz: float = DEFAULTS.haptics.cutoff_hz
    threshold: float = DEFAULTS.haptics.threshold  # Nm above the mean of the window
    window: int = DEFAULTS.haptics.window          # samples
    signal: Literal["norm", "squared_sum"] = "norm"

    @classmethod
    def of(cls, settings: StackConfig) -> DetectorConfig:
        """The filter the stack's configuration gives (its rate is the arm's sample rate)."""
        h = settings.haptics
        return cls(settings.arm.sample_rate_hz, h.cutoff_hz, h.threshold, h.window)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_rate_hz) and self.sample_rate_hz > 0):
            raise ValueError(f"sample_rate_hz must be > 0, got {self.sample_rate_hz}")
        if not (math.isfinite(self.cutoff_hz) and 0 < self.cutoff_hz < self.sample_rate_hz / 2):
            raise ValueError(f"cutoff_hz must be in (0, sample_rate_hz / 2 = {self.sample_rate_hz / 2}), "
                             f"got {self.cutoff_hz}")
        if not (math.isfinite(self.threshold) and self.threshold > 0):
            raise ValueError(f"threshold must be > 0, got {self.threshold}")
        if self.window < 1:
            raise ValueError(f"window must be >= 1 sample, got {self.window}")
        if self.signal not in ("norm", "squared_sum"):
            raise ValueError(f"signal must be 'norm' or 'squared_sum', got {self.signal!r}")


@dataclass(frozen=True)
class DetectorSample:
    """One step of the detector: the total effort, its filtered value, the threshold it met."""

    effort: float
    filtered: float
    threshold: float | None  # None until the window is full
    blocked: bool


class BlockDetector:
    """Feeds effort samples through the thesis filter; :meth:`update` says when a push is blocked."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        self.config = config or DetectorConfig()
        c = self.config
        # y += alpha (x - y): the exact discretisation of 1 / (1 + s / (2 pi fc))
        self._alpha = 1.0 - math.exp(-2.0 * math.pi * c.cutoff_hz / c.sample_rate_hz)
        self.reset()

    def reset(self) -> None:
        """Forgets the history (call at the start of each action)."""
        self._y = 0.0
        self._started = False
        self._recent: deque[float] = deque(maxlen=self.config.window)

    def total_effort(self, efforts: Sequence[float]) -> float:
        """The signal the filter sees: the norm (or the sum of squares) of the joint efforts."""
        squares = 0.0
        for i, e in enumerate(efforts):
            if not math.isfinite(e):
                raise ValueError(f"joint effort {i} is not a finite number: {e!r}")
            squares += e * e
        return math.sqrt(squares) if self.config.signal == "norm" else squares

    def update(self, efforts: Sequence[float]) -> DetectorSample:
        """One sample of joint efforts (Nm) -> filtered value, threshold and the verdict."""
        x = self.total_effort(efforts)
        if not self._started:  # at rest on the first sample: no start-up transient
            self._y = x
            self._started = True
        self._y += self._alpha * (x - self._y)
        y = self._y
        threshold = None
        blocked = False
        if len(self._recent) == self.config.window:
            threshold = sum(self._recent) / len(self._recent) + self.config.threshold
            blocked = y > threshold
        self._recent.append(y)
        return DetectorSample(effort=x, filtered=y, threshold=threshold, blocked=blocked)
