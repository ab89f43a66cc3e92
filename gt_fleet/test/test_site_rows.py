"""Placing a message's entries on the site's rows: any order, absent turbines, unknown and
repeated ids left out and named."""

import numpy as np

from gt_fleet.site_rows import SiteRows


def test_entries_land_on_their_rows_and_the_rest_is_named():
    rows = SiteRows(["a", "b", "c"])
    v = np.arange(8.0).reshape(4, 2)
    p = rows.place(["c", "zz", "a", "c"], np.array([7, 9, 6, 8]), v)
    assert p.present.tolist() == [True, False, True]
    assert p.sample.tolist() == [6, 7, 7] and p.site_sample == 7
    np.testing.assert_array_equal(p.values[0], v[2])
    np.testing.assert_array_equal(p.values[2], v[0])
    assert np.isnan(p.values[1]).all()
    assert p.unknown == ["zz"] and p.repeated == ["c"]


def test_a_clean_message_is_reused_and_an_empty_one_has_no_site_sample():
    rows = SiteRows(["a", "b"])
    first = rows.place(["b", "a"], np.array([3, 3]), np.ones((2, 8)))
    again = rows.place(["b", "a"], np.array([4, 4]), np.zeros((2, 8)))
    assert first.present.all() and again.sample.tolist() == [4, 4]
    assert (again.values == 0).all()
    empty = rows.place([], np.zeros(0, np.int64), np.zeros((0, 8)))
    assert empty.site_sample is None and not empty.present.any()
