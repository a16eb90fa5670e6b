"""PNG plots: both figures are written, non-trivial and sized as configured; the speed
estimate's row appears only for a result with an estimate."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from factories import make_result, with_estimate

from brakesim.record import write_plots
from brakesim.record.plots import speed_and_control_figure


@pytest.mark.parametrize(
    ("wheels", "with_control"), [(("FL", "FR", "RL", "RR"), True), (("W",), False)]
)
def test_plots_are_written(tmp_path, wheels, with_control):
    result = make_result(300, wheels, with_control=with_control)
    paths = write_plots(result, tmp_path / "out", scenario_name="abs_dry")
    assert [p.name for p in paths] == ["plots.png", "forces.png"]
    for p in paths:
        assert p.stat().st_size > 20_000
        image = mpimg.imread(p)
        height, width = image.shape[:2]
        assert 1000 <= width <= 2000
        assert 500 <= height <= 3000
        assert np.std(image[..., :3]) > 0.05  # not a blank canvas
    # one row per wheel below the speed panel
    height = mpimg.imread(paths[0]).shape[0]
    assert height == pytest.approx(100 * (2.6 * (1 + len(wheels)) + 0.8), abs=2)


ESTIMATE_TITLES = {"vehicle speed estimate and true speed", "speed estimate error $v_{est} - v$"}


def _titles(fig) -> set[str]:
    return {ax.get_title() for ax in fig.axes}


def test_estimate_row_only_with_an_estimate(tmp_path):
    """With an estimate: two more panels (and the error's % axis) in one more row of
    2.6 in; the error line is v_est - v and the % line is blank where v <= 5 m/s."""
    import matplotlib.pyplot as plt

    plain = make_result(300, ("FL", "FR", "RL", "RR"), with_control=True, dt_s=0.01)  # 3 s
    result = with_estimate(plain, error_rel=0.02, caps={"FL": (100, 110)})
    fig = speed_and_control_figure(plain, "abs_dry")
    assert not _titles(fig) & ESTIMATE_TITLES
    n_plain = len(fig.axes)
    plt.close(fig)
    fig = speed_and_control_figure(result, "abs_dry")
    assert ESTIMATE_TITLES <= _titles(fig)
    assert len(fig.axes) == n_plain + 3
    error_ax = next(ax for ax in fig.axes if ax.get_title().startswith("speed estimate error"))
    _, error = error_ax.lines[0].get_data()
    np.testing.assert_allclose(error, 0.02 * plain.vx_mps, rtol=1e-12)
    pct_ax = next(ax for ax in fig.axes if ax.get_ylabel() == "error [% of v]")
    _, pct = pct_ax.lines[0].get_data()
    slow = plain.vx_mps <= 5.0
    assert slow.any() and np.isnan(pct[slow]).all()
    np.testing.assert_allclose(pct[~slow], 2.0, rtol=1e-12)
    speed_ax = next(ax for ax in fig.axes if ax.get_title().startswith("vehicle speed estimate"))
    labels = speed_ax.get_legend_handles_labels()[1]
    assert "re-anchoring on FL" in labels and "re-anchoring on FR" not in labels
    plt.close(fig)

    paths = write_plots(result, tmp_path, scenario_name="abs_dry")
    height = mpimg.imread(paths[0]).shape[0]
    assert height == pytest.approx(100 * (2.6 * (2 + 4) + 0.8), abs=2)
