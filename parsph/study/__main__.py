"""One case of ``parsph study --ranks P`` on the ranks of an ``mpirun`` job:
``python -m parsph.study CASE_JSON OUT`` writes the case's result as JSON to OUT."""
from __future__ import annotations

import json
import sys

from parsph.study.case import case_or_failure
from parsph.study.tables import Case


def worker(argv: list[str]) -> int:
    """Run the case ``argv[0]`` (JSON) and write its result to ``argv[1]``."""
    from parsph.parallel.domain import world

    raw = json.loads(argv[0])
    case = Case(raw["problem"], raw["knob"], raw["value"], tuple(raw["sets"]))
    comm = world()
    result = case_or_failure(case, comm)
    if comm.Get_rank() == 0:
        with open(argv[1], "w") as f:
            json.dump(result, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(worker(sys.argv[1:]))
