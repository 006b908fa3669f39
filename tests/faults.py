"""Faults injected from the test side: the ``parsph`` command line with one
function patched, so that the production code carries no test hooks.

    python tests/faults.py --raise RANK:STEP -- run sod --out OUT
    python tests/faults.py --write-delay SECONDS -- run sedov --out OUT

``--raise`` makes ``Simulation.step`` raise on rank RANK once it has taken
step STEP (the other ranks carry on into the next collective: the job must
still end). ``--write-delay`` holds every snapshot open, half written under
its temporary name, for SECONDS before it is closed and renamed. Under
``mpirun`` every rank runs this file and so applies the same patch.
"""
from __future__ import annotations

import argparse
import sys
import time
from contextlib import contextmanager


def raise_at_step(rank: int, step: int) -> None:
    """Patch the class attribute, wherever the class is defined."""
    import parsph.engine

    sim_class = parsph.engine.Simulation
    original = sim_class.step

    def step_then_fail(self):
        dt = original(self)
        if (self.domain.rank, self.step_count) == (rank, step):
            raise RuntimeError(f"injected fault on rank {rank} at step {step}")
        return dt

    sim_class.step = step_then_fail


def delay_snapshot_close(seconds: float) -> None:
    """Every snapshot sleeps with its contents written but its file not yet closed."""
    import parsph.io.snapshot as snapshot

    original = snapshot.collective_file

    @contextmanager
    def slow_file(path, domain):
        with original(path, domain) as opened:
            yield opened
            time.sleep(seconds)

    snapshot.collective_file = slow_file


def main(argv: list[str]) -> int:
    if "--" not in argv:
        raise SystemExit("usage: faults.py [--raise RANK:STEP] [--write-delay S] -- PARSPH ARGS")
    cut = argv.index("--")
    ap = argparse.ArgumentParser(prog="tests/faults.py")
    ap.add_argument("--raise", dest="raise_at", metavar="RANK:STEP")
    ap.add_argument("--write-delay", type=float, metavar="SECONDS")
    opts = ap.parse_args(argv[:cut])
    if opts.raise_at:
        rank, step = (int(v) for v in opts.raise_at.split(":"))
        raise_at_step(rank, step)
    if opts.write_delay:
        delay_snapshot_close(opts.write_delay)
    from parsph.cli import main as parsph_main

    return parsph_main(argv[cut + 1:])


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
