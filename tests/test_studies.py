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


def test_the_radio_budget_takes_medians_and_quartiles_per_strategy_period_and_range(tmp_path):
    from radio_budget import RANGE, PERIOD, STRATEGY, X, YS, budget

    cov, spread = list(YS)
    rows = [{STRATEGY: "mi-levy", PERIOD: 1.0, RANGE: r, X: b, cov: c, spread: 0.1}
            for r, b, c in ((2.0, 10.0, 0.5), (2.0, 30.0, 0.7), (2.0, 20.0, 0.9), (5.0, 100.0, 0.95))]
    rows.append({STRATEGY: "levy", PERIOD: 5.0, RANGE: 2.0, X: 1.0, cov: None, spread: 0.2})  # a missing value
    out = budget(rows)
    assert set(out) == {("levy", 5.0), ("mi-levy", 1.0)}
    assert out[("mi-levy", 1.0)][2.0][X] == (20.0, 15.0, 25.0, 3)
    assert out[("mi-levy", 1.0)][2.0][cov][:2] == (0.7, 0.6) and out[("mi-levy", 1.0)][5.0][cov][3] == 1
    assert out[("levy", 5.0)][2.0][cov][3] == 0 and np.isnan(out[("levy", 5.0)][2.0][cov][0])


def test_frontier_baselines_verdict_names_the_first_to_90_percent_and_where_mi_levy_stands():
    from frontier_baselines import _interval, verdict

    def rows(strategy, t90s, cov):
        return [{"strategy": strategy, "t90": t, "cov_final": cov, "bytes_per_robot_s": 100.0, "balanced": 0.9}
                for t in t90s]

    bed = rows("levy", [None, None], 0.7) + rows("mi-levy", [200.0, 260.0], 0.95) + rows("frontier-cost", [100.0, 140.0], 0.97)
    assert verdict(bed, 300.0) == ("frontier-cost reaches 90 % first (120 s), at 100 B per robot per s, balanced accuracy "
                                   "0.900; information-driven Lévy ranks 2 of 3 (230 s, coverage 0.950)")
    none = rows("levy", [None], 0.7) + rows("mi-levy", [None], 0.8)
    assert verdict(none, 300.0).startswith("mi-levy covers most at T (0.800; none reaches 90 %)")
    assert _interval([100.0, 200.0, 300.0, None, None], 600.0) == "300 [200, > 600]"
