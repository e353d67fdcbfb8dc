"""The studies' own code (studies/: correctness at scale, not part of the package)."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))

from figures import exploration_study_figures  # noqa: E402


def test_fig_7_11b_plots_coverage_at_each_requested_time():
    """The reproduction's Freiburg figure: one coverage line per requested fraction of the run,
    labelled with its time, and no entropy figure without small-domain rows."""
    t = np.arange(0.0, 601.0, 1.0)
    swarm = [{"robots": n, "t": t, "coverage": np.minimum(1.0, t * n / 6000.0), "norms": np.linspace(0.9, 1.0, n)}
             for n in (10, 20, 30)]
    figs = exploration_study_figures([], swarm, coverage_at=(1 / 6, 1 / 3, 1.0))
    assert set(figs) == {"ch7_freiburg.png"}
    ax = figs["ch7_freiburg.png"].axes[1]
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert labels == ["100 s", "200 s", "600 s"]
    at_100 = ax.containers[0].lines[0].get_ydata()  # the first errorbar's medians
    np.testing.assert_allclose(at_100, [1 / 6, 1 / 3, 0.5])


def test_frontier_baselines_rank_runs_that_never_reach_90_percent_last():
    from frontier_baselines import _median_time

    assert _median_time([10.0, None, 30.0], 300.0) == "30"
    assert _median_time([None, None, 30.0], 300.0) == "> 300"
    assert _median_time([10.0, 20.0, 30.0, None], 300.0) == "25"
