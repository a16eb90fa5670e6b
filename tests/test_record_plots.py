"""PNG plots: both figures are written, non-trivial and sized as configured."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from factories import make_result

from brakesim.record import write_plots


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
