"""The FEA's reported peak memory (fem/run.py) is that of its own run, also in a study worker that
runs one design after another in the same process (where the process-lifetime ru_maxrss would
repeat the largest earlier design's peak)."""
import sys

import numpy as np
import pytest

from fem.run import _peak_rss_mb, _reset_peak_rss


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="VmHWM / clear_refs are Linux interfaces")
def test_peak_rss_is_reset_between_runs():
    big = np.ones(400 * 2**20 // 8)          # 400 MB touched
    big[::512] += 1.0
    p_big = _peak_rss_mb()
    del big
    assert _reset_peak_rss()
    after = _peak_rss_mb()
    assert after < p_big - 300              # the earlier 400 MB peak is forgotten
    small = np.ones(100 * 2**20 // 8)       # 100 MB touched after the reset
    small[::512] += 1.0
    assert after + 80 < _peak_rss_mb() < p_big - 200
