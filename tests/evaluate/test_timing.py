"""Time and memory per step: each step's own peak, not the process's peak so far."""

import numpy as np

from bridgetwin.evaluate.timing import StepTimes, reset_peak


def test_each_step_reports_its_own_peak_and_what_it_added():
    times = StepTimes()
    with times.step("large"):
        block = np.ones(40_000_000)  # 305 MiB, touched
        del block
    with times.step("small"):
        small = np.ones(1000)
    large, little = times.steps
    assert large.added_mib > 250
    assert little.added_mib < 30
    # the second step does not inherit the first one's peak (the old report showed the same peak everywhere)
    assert little.peak_rss_mib < large.peak_rss_mib - 200
    assert times.peak_rss_mib == large.peak_rss_mib
    assert small.sum() == 1000


def test_memory_held_from_an_earlier_step_counts_in_the_peak_but_not_in_what_a_step_added():
    times = StepTimes()
    with times.step("load"):
        held = np.ones(20_000_000)  # 153 MiB kept for the next step
    with times.step("use"):
        total = float(held.sum())
    load, use = times.steps
    assert load.added_mib > 120
    assert use.start_rss_mib >= load.start_rss_mib + 120
    assert use.added_mib < 30 and use.peak_rss_mib >= use.start_rss_mib
    assert total == 20_000_000


def test_a_reused_step_has_its_earlier_time_and_no_memory():
    times = StepTimes()
    times.reuse("segment", 12.5)
    record = times.steps[0]
    assert record.reused and record.seconds == 12.5
    assert record.peak_rss_mib is None and record.added_mib is None
    assert times.as_dict()["segment"]["method"] == "reused"
    assert times.peak_rss_mib is None


def test_the_exact_peak_counter_is_used_on_linux():
    times = StepTimes()
    with times.step("x"):
        pass
    assert times.steps[0].method == ("peak counter" if reset_peak() else "sampled")


def test_where_the_peak_counter_cannot_be_reset_the_memory_is_sampled(monkeypatch):
    import time

    from bridgetwin.evaluate import timing

    monkeypatch.setattr(timing, "reset_peak", lambda: False)
    times = StepTimes()
    with times.step("held"):
        block = np.ones(20_000_000)
        time.sleep(0.2)  # held longer than the sampling interval
        del block
    record = times.steps[0]
    assert record.method == "sampled"
    assert record.added_mib > 120
