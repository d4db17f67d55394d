"""Reconciling a stored world model with the shelf seen again (``rules/interference.pl``)."""

from __future__ import annotations

from syrepoe.services.reasoner.world_model import WorldModel
from syrepoe.shared.messages import Observation, PushResult
from syrepoe.shared.shelves import knowledge_base_shelf

REAL = knowledge_base_shelf("real_shelf")  # 2 rows x 3
X0, X1 = REAL.row_centre(0), REAL.row_centre(1)
W, D = REAL.object_type.width, REAL.object_type.depth


def _stored() -> WorldModel:
    """The first visit's model: row 0 full (its front seen, two inferred behind a blocked push),
    row 1 one object at the front."""
    m = WorldModel(REAL)
    m.observe(Observation(1.0, ((X0, D / 2), (X1, D / 2))))
    m.apply_action(PushResult(2.0, X0, D / 2, D, False, travel=0.0005))
    assert [r.count for r in m.rows()] == [3, 1]
    return m


def _dropped_are_gone(m: WorldModel) -> None:
    """A "dropped" verdict takes the belief out of the model (not only says so)."""
    dropped = {r.object_id for r in m.reconciliation() if r.verdict == "dropped"}
    assert dropped and dropped.isdisjoint(o.id for o in m.objects())


def _verdicts_by_pose(m: WorldModel, before: dict[str, tuple[float, float]]
                      ) -> dict[tuple[float, float], tuple[str, str]]:
    """Each remembered belief's verdict, by the pose it had (``before``: the poses by object id)."""
    return {before[r.object_id]: (r.verdict, r.reason) for r in m.reconciliation()}


def test_taken_fronts_are_dropped_and_what_stood_behind_them_is_kept() -> None:
    m = _stored()
    poses = {o.id: (round(o.x, 3), round(o.y, 3)) for o in m.objects()}
    m.begin_visit()
    # customers took row 0's front and row 1's only object: the camera sees row 0's second
    m.observe(Observation(3600.0, ((X0, 1.5 * D),)))
    got = {poses[r.object_id]: r for r in m.reconciliation()}
    assert got[(round(X0, 3), round(D / 2, 3))].verdict == "dropped"
    assert "taken" in got[(round(X0, 3), round(D / 2, 3))].reason
    assert got[(round(X1, 3), round(D / 2, 3))].verdict == "dropped"
    assert got[(round(X0, 3), round(1.5 * D, 3))].verdict == "confirmed"
    behind = got[(round(X0, 3), round(2.5 * D, 3))]
    assert behind.verdict == "kept" and "out of a customer's reach" in behind.reason
    assert [r.count for r in m.rows()] == [2, 0]  # memory: row 0's back object is still known
    _dropped_are_gone(m)


def test_what_is_hidden_behind_a_product_put_back_is_dropped() -> None:
    m = _stored()
    m.begin_visit()
    # row 0's front taken and another product put in its place, off centre: a customer reached in
    askew = X0 + 0.3 * W
    m.observe(Observation(3600.0, ((askew, D / 2), (X1, D / 2))))
    verdicts = [r for r in m.reconciliation()]
    dropped = [r for r in verdicts if r.verdict == "dropped"]
    assert len(dropped) == 3  # the taken front (seen no more where it was) and both objects behind it
    assert sum("reached into the lane" in r.reason for r in dropped) == 2
    assert [r.verdict for r in verdicts if r.verdict != "dropped"] == ["confirmed"]  # row 1's front
    _dropped_are_gone(m)
    assert [r.count for r in m.rows()] == [1, 1]  # the put-back alone in row 0
    # Eq. 3.2 for the put-back, aimed short of the centre by its pose's standard deviation along x
    sigma = next(o.sigma for o in m.objects() if o.x == askew)
    assert sigma is not None
    sigma_x = sigma[0]
    assert [(round(s.dx, 4)) for s in m.suggestions()] == [round(X0 - askew + sigma_x, 4)]


def test_a_belief_seen_off_its_pose_within_the_margin_is_revised() -> None:
    m = _stored()
    m.begin_visit()
    m.observe(Observation(3600.0, ((X0 + 0.15 * W, D / 2), (X1 + 0.02 * W, D / 2))))
    v = sorted(r.verdict for r in m.reconciliation())
    assert v == ["confirmed", "kept", "kept", "revised"]


def test_a_belief_contradicted_by_a_newer_sighting_is_dropped_as_a_conflict() -> None:
    m = _stored()
    before = {o.id: (round(o.x, 3), round(o.y, 3)) for o in m.objects()}
    m.begin_visit()
    # row 0's front still there; a new object seen beside the hidden second one, overlapping it
    m.observe(Observation(3600.0, ((X0, D / 2), (X0 + 0.6 * W, 1.5 * D), (X1, D / 2))))
    got = _verdicts_by_pose(m, before)
    assert got[(round(X0, 3), round(1.5 * D, 3))] == ("dropped", "it intersects an object seen now")
    # and the one behind it stood behind the new one, which a customer put there
    assert got[(round(X0, 3), round(2.5 * D, 3))][1].endswith("a customer reached into the lane")
    assert got[(round(X0, 3), round(D / 2, 3))][0] == "confirmed"
    _dropped_are_gone(m)


def test_only_the_visits_first_observation_reconciles_and_a_snapshot_keeps_the_beliefs() -> None:
    m = _stored()
    m.begin_visit()
    facts, last_t = m.facts(), m.last_t
    m.observe(Observation(3600.0, ((X0, 1.5 * D),)))
    first = m.reconciliation()
    m.observe(Observation(3601.0, ()))  # a later image decides nothing about the stored beliefs
    assert m.reconciliation() == first
    # the journal's snapshot of a model loaded for a visit holds the beliefs to reconcile
    again = WorldModel(REAL)
    again.restore(facts, last_t)
    again.observe(Observation(3600.0, ((X0, 1.5 * D),)))
    assert again.reconciliation() == first


def test_without_a_visit_there_is_nothing_to_reconcile() -> None:
    m = _stored()
    m.observe(Observation(5.0, ((X0, 1.5 * D),)))
    assert m.reconciliation() == []


def test_a_camera_that_misses_markers_still_drops_what_customers_took() -> None:
    """Under the pose filter with a miss rate, one miss only lowers a belief's probability; a
    stored belief was kept so after a customer took it (17 of 36 noisy store revisits ended done
    at once on a shelf that was not full). A visit starts every stored belief at a prior of 0.5
    (customers take products): one miss where the view shows its place drops it, one sighting
    confirms it, and what is hidden is kept."""
    from syrepoe.services.reasoner.world_model import PoseFilter, use_pose_filter

    use_pose_filter(PoseFilter(sight_noise=0.004, miss_rate=0.1, spurious_rate=0.01))
    try:
        test_taken_fronts_are_dropped_and_what_stood_behind_them_is_kept()
    finally:
        use_pose_filter(PoseFilter())
