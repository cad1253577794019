import numpy as np

from beamrig.rig.cycle_stats import CycleStats


def test_ring_summary_and_recent_window():
    stats = CycleStats(capacity=100)
    for k in range(250):  # wraps twice: only the last 100 remain
        stats.record(float(k), float(k) if k % 2 else float("nan"), 1.0, overrun=k % 50 == 0)
    assert stats.count == 250 and stats.overruns == 5
    summary = stats.summary().to_json()
    assert list(summary) == [f"{n}_{q}_us" for n in ("lateness", "latency", "compute")
                             for q in ("p50", "p99", "p999", "max")]  # the JSON contract's keys
    assert summary["lateness_max_us"] == 249.0
    assert summary["lateness_p50_us"] == np.percentile(np.arange(150, 250), 50)
    assert summary["latency_max_us"] == 249.0  # NaN (no fresh sample) is left out
    assert stats.recent_percentile("lateness_us", 100, window=10) == 249.0
    assert stats.recent_percentile("lateness_us", 0, window=10) == 240.0
    assert np.isnan(CycleStats(10).recent_percentile("lateness_us", 50))
