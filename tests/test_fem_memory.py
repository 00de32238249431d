"""The FEA's reported peak memory (fem/run.py) is that of its own run, also in a study worker that
runs one design after another in the same process (where the process-lifetime ru_maxrss would
repeat the largest earlier design's peak)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# in a fresh interpreter: the test process's own allocator state (memory freed by earlier tests and
# kept by it) would decide whether a new array raises the resident set at all
SCRIPT = """
import json, numpy as np
from fem.run import _peak_rss_mb, _reset_peak_rss
big = np.ones(400 * 2**20 // 8); big[::512] += 1.0      # 400 MB touched
p_big = _peak_rss_mb()
del big
ok = _reset_peak_rss()
after = _peak_rss_mb()
small = np.ones(100 * 2**20 // 8); small[::512] += 1.0  # 100 MB touched after the reset
print(json.dumps({"p_big": p_big, "ok": ok, "after": after, "small": _peak_rss_mb()}))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="VmHWM / clear_refs are Linux interfaces")
def test_peak_rss_is_reset_between_runs():
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"})
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["ok"]
    assert r["after"] < r["p_big"] - 300                      # the earlier 400 MB peak is forgotten
    assert r["after"] + 80 < r["small"] < r["p_big"] - 200    # and the new 100 MB one is seen
