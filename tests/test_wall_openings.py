"""roomenv.scene.wall_openings: the solid parts of a wall once its doors and windows are cut out
(spans worked out by hand)."""

from roomenv.scene.wall_openings import solid_spans


def area(spans):
    return sum((b - a) * (top - bottom) for a, b, bottom, top in spans)


def test_a_wall_without_openings_is_one_span():
    assert solid_spans(0.0, 4.0, 2.5, [], min_size=1e-3) == [(0.0, 4.0, 0.0, 2.5)]


def test_a_door_leaves_the_wall_either_side_and_the_lintel_above_it():
    spans = solid_spans(0.0, 4.0, 2.5, [(1.0, 2.0, 0.0, 2.1)], min_size=1e-3)
    assert spans == [(0.0, 1.0, 0.0, 2.5), (1.0, 2.0, 2.1, 2.5), (2.0, 4.0, 0.0, 2.5)]
    assert abs(area(spans) - (4.0 * 2.5 - 1.0 * 2.1)) < 1e-9


def test_a_window_leaves_the_sill_below_and_the_lintel_above():
    spans = solid_spans(0.0, 3.0, 2.5, [(1.0, 2.0, 0.9, 2.0)], min_size=1e-3)
    assert sorted(spans) == [(0.0, 1.0, 0.0, 2.5), (1.0, 2.0, 0.0, 0.9), (1.0, 2.0, 2.0, 2.5),
                             (2.0, 3.0, 0.0, 2.5)]


def test_openings_are_taken_in_order_along_the_wall_and_clipped_to_it():
    # given out of order; the second runs past the wall's end; a third misses the wall entirely
    spans = solid_spans(1.0, 5.0, 2.0, [(4.5, 6.0, 0.0, 1.5), (0.5, 1.5, 0.5, 1.0), (7.0, 8.0, 0.0, 1.0)],
                        min_size=1e-3)
    assert sorted(spans) == [(1.0, 1.5, 0.0, 0.5), (1.0, 1.5, 1.0, 2.0), (1.5, 4.5, 0.0, 2.0),
                             (4.5, 5.0, 1.5, 2.0)]
    assert all(1.0 <= a < b <= 5.0 for a, b, _, _ in spans)


def test_overlapping_openings_leave_no_overlapping_spans():
    spans = solid_spans(0.0, 4.0, 2.0, [(1.0, 2.0, 0.0, 1.8), (1.5, 3.0, 0.0, 1.8)], min_size=1e-3)
    assert abs(area(spans) - (4.0 * 2.0 - 2.0 * 1.8)) < 1e-9


def test_slivers_under_min_size_are_left_out():
    # the door reaches to 1.99 of a 2.0 wall: the 1 cm lintel goes at min_size 0.05, stays at 0.001
    cuts = [(1.0, 2.0, 0.0, 1.99)]
    assert (1.0, 2.0, 1.99, 2.0) not in solid_spans(0.0, 3.0, 2.0, cuts, min_size=0.05)
    assert len(solid_spans(0.0, 3.0, 2.0, cuts, min_size=0.001)) == 3
    # an opening flush with the wall's start leaves no zero-width span before it
    assert all(b > a for a, b, _, _ in solid_spans(0.0, 3.0, 2.0, [(0.0, 1.0, 0.0, 2.0)], min_size=0.0))
