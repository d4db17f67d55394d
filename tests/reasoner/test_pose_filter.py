"""The Kalman pose filter (thesis Sec. 5.2; ``rules/observation.pl``): a Gaussian per object,
association by Mahalanobis distance, pushes widen it, and a probability of existence."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from syrepoe.services.reasoner.world_model import PoseFilter, WorldModel, use_pose_filter
from syrepoe.shared.messages import Observation, PlaceResult, PushResult, ShelfSpec
from tests.conftest import seen, slot
from tests.reasoner.test_observation import seen_20_mm_deeper_is_the_same_object
from tests.reasoner.test_observation import test_pose_beyond_margin_is_another_object as beyond_the_margin


@pytest.fixture
def noisy_camera() -> Iterator[PoseFilter]:
    """A camera that misses a marker one time in ten and sees a false one one time in a hundred."""
    f = PoseFilter(sight_noise=0.008, miss_rate=0.1, spurious_rate=0.01)
    use_pose_filter(f)
    yield f
    use_pose_filter(PoseFilter())


def test_two_sightings_are_averaged_and_the_pose_grows_certain(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    m.observe(Observation(1.0, ((x, y),), distances=(0.5,)))
    (first,) = m.objects()
    m.observe(Observation(2.0, ((x + 0.004, y - 0.004),), distances=(0.5,)))
    (o,) = m.objects()
    assert o.id == first.id
    assert o.x == pytest.approx(x + 0.002) and o.y == pytest.approx(y - 0.002)  # equal variances: the mean
    assert first.sigma is not None and o.sigma is not None
    assert o.sigma[0] == pytest.approx(first.sigma[0] / 2 ** 0.5)  # two measurements: sigma / sqrt 2
    assert first.sigma[0] == pytest.approx(0.004 * 0.5)  # sight_noise x the marker's distance


def test_a_pose_beyond_the_margin_but_within_the_noise_is_the_same_object(real_shelf: ShelfSpec,
                                                                         noisy_camera: PoseFilter) -> None:
    # 20 mm > the margin's 14 mm (the paper's rule makes it another object), but the camera's noise
    # at 1 m is 8 mm: the Mahalanobis distance is within the gate
    assert seen_20_mm_deeper_is_the_same_object(WorldModel(real_shelf), real_shelf)


@pytest.mark.usefixtures("paper_rule")
def test_the_paper_rule_makes_it_another_object(real_shelf: ShelfSpec) -> None:
    beyond_the_margin(real_shelf)  # the same case as under the filter, under the paper's rule


def test_an_outlier_beyond_the_gate_moves_a_known_pose_only_as_far_as_the_gate(real_shelf: ShelfSpec) -> None:
    """A sighting 20 mm to the side of a pose seen twice (4 mm noise across at 0.5 m: 2 mm) is far
    beyond the 99% gate: before, a new object, and the conflict rule dropped the well-known one (at the last
    image before it was hidden, the model kept it 20 mm off). Now the same object, moved by a
    Huber update (as a pose on the gate would move it, not 20 mm), its variance opened up to a
    third of the residual so that the next sightings correct it at once."""
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    for t in (1.0, 2.0):
        m.observe(Observation(t, ((x, y),), distances=(0.5,)))
    (known,) = m.objects()
    m.observe(Observation(3.0, ((x + 0.02, y),), distances=(0.5,)))
    (o,) = m.objects()
    assert o.id == known.id and 0 < o.x - x < 0.01, o
    assert o.sigma is not None and o.sigma[0] == pytest.approx(0.02 / 3)
    for t in (4.0, 5.0, 6.0):  # the camera was wrong: three good sightings bring it back
        m.observe(Observation(t, ((x, y),), distances=(0.5,)))
    (o,) = m.objects()
    assert abs(o.x - x) < 0.002, o


def test_a_push_widens_the_pose_in_proportion_to_its_distance(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    m.apply_action(PlaceResult(1.0, x, y))
    (placed,) = m.objects()
    d = real_shelf.object_type.depth
    m.apply_action(PushResult(2.0, x, y, d, True))
    (pushed,) = m.objects()
    assert placed.sigma is not None and pushed.sigma is not None
    assert pushed.sigma[0] == pytest.approx(placed.sigma[0])  # along x: as certain as before
    assert pushed.sigma[1] ** 2 == pytest.approx(placed.sigma[1] ** 2 + (0.1 * d) ** 2)


def test_a_placed_object_is_as_certain_as_the_arm(real_shelf: ShelfSpec) -> None:
    """A place puts the object where the hand let go (``reasoner.place_noise``, 2 mm), far better
    than one sighting (4 mm at 1 m): a noisy sighting moves it a little, not half way (the push
    that followed, aimed at a pose 5 mm off, turned the chain behind it askew in PyBullet)."""
    m = WorldModel(real_shelf)
    x, y = slot(real_shelf, 0, 0)
    m.apply_action(PlaceResult(1.0, x, y))
    (placed,) = m.objects()
    assert placed.sigma == pytest.approx((0.002, 0.002))
    m.observe(Observation(2.0, ((x + 0.008, y),), distances=(1.0,)))
    (o,) = m.objects()
    assert o.x - x == pytest.approx(0.008 * 0.002**2 / (0.002**2 + 0.004**2))  # the Kalman gain: a fifth


def test_a_missed_marker_lowers_the_belief_and_repeated_misses_remove_it(real_shelf: ShelfSpec,
                                                                         noisy_camera: PoseFilter) -> None:
    m = WorldModel(real_shelf)
    front = slot(real_shelf, 0, 0)
    seen(m, 1.0, front)
    seen(m, 2.0, front)
    before = m.objects()[0].existence
    seen(m, 3.0)  # nothing hides it, yet no marker: a miss, or it is gone
    (o,) = m.objects()
    assert o.existence < before
    for t in (4.0, 5.0, 6.0):
        seen(m, t)
    assert m.objects() == []


def test_without_misses_an_unseen_object_goes_at_once(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)  # the default sensing model misses nothing
    seen(m, 1.0, slot(real_shelf, 0, 0))
    seen(m, 2.0)
    assert m.objects() == []


def test_a_new_sighting_is_only_as_likely_as_the_camera_is_honest(real_shelf: ShelfSpec,
                                                                  noisy_camera: PoseFilter) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 0, 0))
    assert m.objects()[0].existence == pytest.approx(0.99)
    seen(m, 2.0, slot(real_shelf, 0, 0))
    assert m.objects()[0].existence > 0.99


def test_a_store_visit_widens_the_stored_poses(real_shelf: ShelfSpec) -> None:
    m = WorldModel(real_shelf)
    seen(m, 1.0, slot(real_shelf, 0, 0))
    seen(m, 2.0, slot(real_shelf, 0, 0))
    m.begin_visit()
    (o,) = m.objects()
    margin = m.pose_margin * real_shelf.object_type.width
    assert o.sigma is not None and o.sigma[0] == pytest.approx(margin)


def test_a_seen_pose_is_less_certain_in_depth_than_across(real_shelf: ShelfSpec) -> None:
    """A marker's range is less certain than its place across the image (perception in PyBullet:
    ~2 mm rms per m of range across, 7-11 mm into the shelf, biased deep): a placed object seen
    six times 15 mm too deep from 0.52 m (the traced PyBullet case, 8 mm of sensing noise) stays
    within 5 mm of where the arm put it; six sightings 15 mm to the side move it twice as far.
    With one noise for both axes the deep sightings pulled it 8 mm, a later one 17 mm deep
    opened its variance, and the belief ended 13 mm deep: beyond the margin."""
    use_pose_filter(PoseFilter(sight_noise=0.0089, sight_depth_noise=0.0144, miss_rate=0.1))
    try:
        moved = []
        for dx, dy in ((0.0, 0.015), (0.015, 0.0)):
            m = WorldModel(real_shelf)
            x, y = slot(real_shelf, 0, 0)
            m.apply_action(PlaceResult(1.0, x, y, True))
            for t in range(6):
                m.observe(Observation(2.0 + t, ((x + dx, y + dy),), distances=(0.52,)))
            (o,) = m.objects()
            moved.append(math.hypot(o.x - x, o.y - y))
        assert moved[0] < 0.005 < 0.007 < moved[1], moved
    finally:
        use_pose_filter(PoseFilter())
