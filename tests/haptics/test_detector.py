"""The thesis' block detector on synthetic effort signals (the real torque signal comes with
the PyBullet world)."""

from __future__ import annotations

import math
import random

import pytest

from syrepoe.services.haptics.detector import BlockDetector, DetectorConfig

RATE = 240.0


def _push(slope: float, contact_at: float | None, seconds: float = 1.5, noise: float = 0.05,
          seed: int = 0, saturation: float = 8.0) -> list[list[float]]:
    """Seven joint efforts: a push at a steady load with noise, and from ``contact_at`` on
    a load that grows by ``slope`` Nm/s in norm (a position-controlled arm pressing on)
    until ``saturation`` Nm above the start."""
    rng = random.Random(seed)
    base = [4.0, -12.0, 2.0, 9.0, 0.5, 1.5, 0.2]
    direction = [v / math.sqrt(sum(b * b for b in base)) for v in base]
    samples = []
    for i in range(int(seconds * RATE)):
        t = i / RATE
        extra = 0.0 if contact_at is None or t < contact_at else min(saturation, slope * (t - contact_at))
        samples.append([b + extra * d + rng.gauss(0, noise) for b, d in zip(base, direction, strict=True)])
    return samples


def _first_trigger(detector: BlockDetector, samples: list[list[float]]) -> float | None:
    for i, s in enumerate(samples):
        if detector.update(s).blocked:
            return i / RATE
    return None


def test_free_push_never_triggers() -> None:
    # a free push: the load grows by a third of a Nm (measured in PyBullet: <= 0.33 Nm in norm)
    for seed in range(20):
        samples = _push(slope=0.33 / 0.1, contact_at=0.5, seed=seed, saturation=0.33)
        assert _first_trigger(BlockDetector(), samples) is None


@pytest.mark.parametrize("slope", [150.0, 250.0, 400.0])
def test_blocked_push_triggers_soon_after_contact(slope: float) -> None:
    # pressing on against the block until the force limit (15 Nm above the free load)
    t = _first_trigger(BlockDetector(), _push(slope=slope, contact_at=0.8, saturation=15.0))
    assert t is not None and 0.8 < t <= 0.8 + 0.08


def test_trigger_slope_is_the_threshold_over_the_window_lag() -> None:
    # 2 Nm / (5.5 / 240 s) = 87 Nm/s: just below it never fires, well above it does
    assert _first_trigger(BlockDetector(), _push(slope=70.0, contact_at=0.5, saturation=40.0, noise=0.0)) is None
    assert _first_trigger(BlockDetector(), _push(slope=110.0, contact_at=0.5, saturation=40.0, noise=0.0))


def test_a_slow_rise_is_no_block() -> None:
    # The window follows a slow drift (say more objects gathered by the push): no trigger.
    assert _first_trigger(BlockDetector(), _push(slope=20.0, contact_at=0.5)) is None


def test_squared_sum_false_fires_where_the_norm_does_not() -> None:
    # measured in PyBullet: on the plain sum of squares the thesis threshold fires on a free push.
    samples = _push(slope=0.33 / 0.1, contact_at=0.5, saturation=0.33)
    assert _first_trigger(BlockDetector(DetectorConfig(signal="squared_sum")), samples) is not None
    assert _first_trigger(BlockDetector(), samples) is None


def test_window_fills_before_any_verdict_and_reset_forgets() -> None:
    d = BlockDetector(DetectorConfig(window=10))
    out = [d.update([1.0] * 7) for _ in range(10)]
    assert all(s.threshold is None and not s.blocked for s in out)
    assert d.update([1.0] * 7).threshold == pytest.approx(math.sqrt(7) + 2.0)
    d.reset()
    assert d.update([30.0] * 7).threshold is None  # a fresh start, not a jump from 1 to 30


def test_the_low_pass_has_the_cutoff_it_is_given() -> None:
    # a step after rest: the first-order filter's response 1 - exp(-2 pi fc n / fs), sample by sample
    config = DetectorConfig(sample_rate_hz=240.0, cutoff_hz=3.0)
    d = BlockDetector(config)
    d.update([0.0] * 7)
    step = [d.update([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).filtered for _ in range(40)]
    for n, y in enumerate(step, start=1):
        assert y == pytest.approx(1.0 - math.exp(-2.0 * math.pi * 3.0 * n / 240.0), rel=1e-9)
    # 40 samples (a sixth of a second) reach 1 - exp(-pi) = 96% of the step: no faster, no slower
    assert 0.95 < step[-1] < 0.97


def test_bad_config_and_input() -> None:
    with pytest.raises(ValueError, match=r"cutoff_hz must be in \(0, sample_rate_hz / 2 = 120.0\), got 200.0"):
        DetectorConfig(sample_rate_hz=240.0, cutoff_hz=200.0)  # says the bound it broke
    with pytest.raises(ValueError, match=r"sample_rate_hz must be > 0, got 0\.0"):
        DetectorConfig(sample_rate_hz=0.0)
    with pytest.raises(ValueError, match="window must be >= 1"):
        DetectorConfig(window=0)
    with pytest.raises(ValueError, match="joint effort 2 is not a finite number"):
        BlockDetector().update([1.0, 2.0, math.nan])
