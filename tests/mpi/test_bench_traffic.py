"""``parsph bench`` on several ranks: the traffic it reports adds up. Every
point-to-point byte one rank sends, another receives, so the totals over the
ranks agree; collectives and messages are there; the memory fields are each
rank's own (the store holds about 1/P of the particles' bytes)."""
import numpy as np
import pytest
from mpi4py import MPI

from parsph import bench


@pytest.mark.mpi(min_size=2)
def test_bench_traffic_adds_up():
    r = bench.run_bench("evrard", 4000, 1, None, MPI.COMM_WORLD)
    P = MPI.COMM_WORLD.Get_size()
    sent = np.array(r["p2p_sent_per_rank_per_step"])
    got = np.array(r["p2p_received_per_rank_per_step"])
    assert sent.size == P and sent.sum() == got.sum() > 0
    assert min(r["collective_received_per_rank_per_step"]) > 0
    assert min(r["messages_sent_per_rank_per_step"]) > 0
    # p2p + collective bytes are all the received bytes (the allgathered ones included)
    assert np.all(got <= np.array(r["bytes_received_per_rank_per_step"]) + 1e-9)
    store = np.array(r["store_bytes_per_rank"])
    assert abs(store.sum() / store.max() / P - 1) < 0.5
    assert min(r["peak_rss_per_rank"]) > store.max()
