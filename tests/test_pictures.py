"""Pictures frame their own data: the CS profile comparison and the backlash map follow the gear."""
from __future__ import annotations

import numpy as np
import pytest

from casefile import load_case
from conjugate.profile.arcfit import FlankFit, fit_flank
from conjugate.profile.toothspace import CSToothSpace
from pipeline.studies.scaling import scaled

from test_arcfit import chain_points

CASE = load_case("cases/dca160.toml")
FIT = FlankFit(0.2907, 25.7960, -1.3703, 0.0467, 0.7474, 0.3913)


def _data(case, s: float):
    f = FlankFit(FIT.xT * s, FIT.yT * s, FIT.alpha, FIT.L * s, FIT.rho_c * s, FIT.rho_v * s)
    q = chain_points(f, up=0.15 * s, down=0.25 * s) + np.array([1e-4 * s, 0.0])
    fr = fit_flank(q, "lsq")
    return {"precise": (q, fr, CSToothSpace.from_case(case, fr.fit, "precise"))}


@pytest.mark.parametrize("s", [0.3, 1.0, 1.6])
def test_profile_comparison_frames_the_flank_of_any_gear(s):
    """The right panel holds the right half of every tooth space and every magnified point, which fill
    it (at least 90 % of its width or height): for dca160 and for the same gear scaled by 0.3 and 1.6,
    whose flanks lie nowhere near dca160's (the panel had fixed axes x 0.15–0.55, y 25.45–26.05 mm)."""
    import matplotlib.pyplot as plt

    from conjugate.stages.profile import compare_figure

    case = CASE if s == 1.0 else scaled(CASE, s)
    data = _data(case, s)
    fig = compare_figure(case, data)
    ax = fig.axes[1]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    pts = np.concatenate([ln.get_xydata() for ln in ax.get_lines()])
    assert pts[:, 0].min() >= x0 and pts[:, 0].max() <= x1 and pts[:, 1].min() >= y0 and pts[:, 1].max() <= y1
    fill = max(np.ptp(pts[:, 0]) / (x1 - x0), np.ptp(pts[:, 1]) / (y1 - y0))
    assert fill > 0.9, fill
    plt.close(fig)


def test_backlash_map_colour_range_is_its_own_data():
    """The colour range runs from the map's least backlash (interference) to the engaged pairs' largest
    (the teeth out of engagement are far above: shown grey), for a map in µm of any size; 0 stays the
    centre of the diverging map, also without interference."""
    import matplotlib.pyplot as plt

    from conjugate.backlash.cycle import BacklashMap, engaged_mask
    from conjugate.stages.backlash import colour_range, map_figure

    rng = np.random.default_rng(0)
    zf, n = 40, 90
    phi2 = np.arange(n) * 4.0
    phi1 = (phi2[None, :] + 9.0 * np.arange(zf)[:, None]) % 360.0 - 180.0
    zones = [(3.0, 40.0)]
    for scale, shift in ((1.0, -0.3), (20.0, 0.0), (0.05, 0.2)):
        b = scale * (rng.random((zf, n)) + shift)
        eng = np.zeros(b.shape, bool)
        for ax_ in (0, 1):
            for sd in (1, -1):
                eng |= engaged_mask(phi1, zones, sd, ax_)
        b[~eng] += 100.0 * scale            # out of engagement: far apart
        bm = BacklashMap(phi2, np.arange(zf), phi1, b, np.zeros(b.shape, int), np.ones(b.shape, bool), 0)
        lo, hi = colour_range(bm, zones)
        assert hi == pytest.approx(b[eng].max()) and lo == pytest.approx(min(b.min(), -0.1 * hi))
        fig = map_figure(CASE, {"precise": bm}, zones)
        norm = fig.axes[0].collections[0].norm
        assert norm.vmin == lo and norm.vmax == hi and norm.vcenter == 0.0
        plt.close(fig)
