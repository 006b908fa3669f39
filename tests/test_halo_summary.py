"""The halo summary (the boxes every rank allgathers to find its exchange partners)."""
import numpy as np
import pytest

from parsph.parallel.halo import SUMMARY_BOXES, _summary


def summary_by_numpy(groups, start, end, box_lo, box_hi, reach, kernel_h):
    """The summary's definition: runs of groups as numpy's array_split cuts them."""
    out = np.empty((SUMMARY_BOXES, 8))
    out[:, 0:3], out[:, 3:6], out[:, 6:8] = np.inf, -np.inf, -1.0
    for b, run in enumerate(np.array_split(np.arange(groups.size), SUMMARY_BOXES)):
        if run.size:
            g = groups[run]
            out[b, 0:3], out[b, 3:6] = box_lo[g].min(axis=0), box_hi[g].max(axis=0)
            out[b, 6] = reach[run].max()
            out[b, 7] = max([0.0] + [kernel_h[i] for x in g for i in range(start[x], end[x])])
    return out


@pytest.mark.parametrize("n_groups", [0, 1, 5, 8, 9, 17, 120])
def test_summary_covers_each_run_of_groups(n_groups):
    rng = np.random.default_rng(n_groups)
    nodes = 200
    start = np.sort(rng.integers(0, 2000, nodes))
    end = start + rng.integers(1, 20, nodes)
    groups = np.sort(rng.choice(nodes, n_groups, replace=False)).astype(np.int64)
    box_lo = rng.normal(size=(nodes, 3))
    box_hi = box_lo + rng.uniform(size=(nodes, 3))
    reach = rng.uniform(size=n_groups)
    kernel_h = rng.uniform(size=2100)
    got = _summary(groups, start, end, box_lo, box_hi, reach, kernel_h)
    assert np.array_equal(got, summary_by_numpy(groups, start, end, box_lo, box_hi, reach,
                                                kernel_h))
    empty = got[:, 6] < 0
    assert empty.sum() == max(SUMMARY_BOXES - n_groups, 0)
    assert np.all(got[empty, 0:3] == np.inf) and np.all(got[empty, 3:6] == -np.inf)
