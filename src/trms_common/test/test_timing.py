"""Loop-latency statistics against numpy's percentiles."""
import numpy as np

from trms_common.timing import BIN_NS, LatencyStats


def test_percentiles_on_time_share_and_max_match_the_samples():
    rng = np.random.default_rng(4)
    lat = (rng.exponential(300_000, 20_000) + 50_000).astype(np.int64)   # ns
    st = LatencyStats(1_000_000)
    for v in lat.tolist():
        st.add(v)
    s = st.summary()
    for q in (50, 99):
        exact = np.percentile(lat, q) * 1e-3
        assert exact <= s[f'latency_p{q}_us'] <= exact + BIN_NS * 1e-3 + 1e-9
    assert s['latency_max_us'] == lat.max() * 1e-3
    assert s['on_time_fraction'] == np.mean(lat < 1_000_000)
    assert s['answered'] == lat.size


def test_no_sample_reads_nan_and_late_arrivals_are_kept():
    st = LatencyStats(1_000_000)
    assert np.isnan(st.summary()['latency_p50_us'])
    st.add(10**9)                   # one second late: beyond the histogram, still the max
    assert st.summary()['latency_max_us'] == 1e6 and st.summary()['on_time_fraction'] == 0.0
