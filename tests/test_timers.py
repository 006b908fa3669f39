"""Phase timers: a phase timed inside another is booked once, to itself."""
import pytest

from parsph import timers as timers_mod
from parsph.timers import Timers


def test_nested_phases_are_taken_out_of_the_enclosing_one(monkeypatch):
    clock = [0.0]
    monkeypatch.setattr(timers_mod.time, "perf_counter", lambda: clock[0])
    t = Timers()
    with t("gravity"):
        clock[0] += 5.0
        with t("exchange"):
            clock[0] += 3.0
            with t("tree"):
                clock[0] += 1.0
        clock[0] += 2.0
    with t("exchange"):
        clock[0] += 4.0
    assert t.total["gravity"] == 7.0 and t.total["exchange"] == 7.0 and t.total["tree"] == 1.0
    assert sum(t.total.values()) == clock[0]  # the shares add up to the wall time
    assert t.step == t.total


def test_a_failing_phase_still_books_and_unwinds(monkeypatch):
    clock = [0.0]
    monkeypatch.setattr(timers_mod.time, "perf_counter", lambda: clock[0])
    t = Timers()
    with pytest.raises(ValueError):
        with t("force"):
            clock[0] += 1.0
            with t("exchange"):
                clock[0] += 2.0
                raise ValueError
    with t("io"):
        clock[0] += 1.0
    assert (t.total["force"], t.total["exchange"], t.total["io"]) == (1.0, 2.0, 1.0)
