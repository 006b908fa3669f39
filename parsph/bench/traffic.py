"""What one rank spends besides time in ``parsph bench CASE``: the bytes of the
timed steps split into point-to-point and collective traffic (from
:attr:`Domain.log`), the messages it sent, and its memory (the particle store's
arrays, the process's current and peak resident set)."""
from __future__ import annotations

import os
import resource
from typing import Any, Callable

#: the kind Domain.log gives point-to-point exchanges; every other kind is a collective
P2P = "p2p"


def logged(domain, work: Callable[[], Any]) -> Callable[[], dict]:
    """``work`` wrapped to record the domain's log and message count across it;
    calling the wrapper runs ``work`` and returns the traffic of that call
    (:func:`split_log` plus ``messages_sent``). The log is switched off again
    before returning, so the bench's own gathers afterwards are not counted."""
    def run() -> dict:
        msgs0, domain.log = domain.messages_sent, []
        try:
            work()
        finally:
            log, domain.log = domain.log, None
        return {**split_log(log), "messages_sent": domain.messages_sent - msgs0}
    return run


def split_log(log: list[tuple[str, int, int]]) -> dict:
    """Bytes out and in of a Domain.log, point-to-point against collectives, and
    the number of collective calls (each costs latencies even when it is small)."""
    p2p = [(o, i) for kind, o, i in log if kind == P2P]
    coll = [(o, i) for kind, o, i in log if kind != P2P]
    return {"p2p_sent": sum(o for o, _ in p2p), "p2p_received": sum(i for _, i in p2p),
            "collective_sent": sum(o for o, _ in coll),
            "collective_received": sum(i for _, i in coll), "collective_calls": len(coll)}


def store_bytes(store) -> int:
    """Bytes of the particle store's arrays (the fields the active effects declared)."""
    return int(sum(store[name].nbytes for name in store.names))


def peak_rss_bytes() -> int:
    """Peak resident set of this process (ru_maxrss is in KB on Linux)."""
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def current_rss_bytes() -> int:
    """Resident set of this process now (/proc/self/statm, in pages; 0 where absent)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except OSError:
        return 0
    return pages * os.sysconf("SC_PAGE_SIZE")


def memory() -> dict:
    """Current and peak RSS in bytes (the store's bytes need the store: :func:`store_bytes`).
    The kernel's high-water mark can trail the current RSS by a few pages (it is
    synced lazily), so the peak is at least the current."""
    rss = current_rss_bytes()
    return {"rss": rss, "peak_rss": max(rss, peak_rss_bytes())}
