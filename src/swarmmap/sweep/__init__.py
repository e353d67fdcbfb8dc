"""Parameter sweeps: many trials of one command over a grid of scenario keys, on Dask or in-process.

:mod:`~swarmmap.sweep.spec` reads and checks a sweep file and expands its trials,
:mod:`~swarmmap.sweep.run` runs them, :mod:`~swarmmap.sweep.results` reads the results back and
draws them; the built-in sweeps (the thesis's parameter studies) are ``builtin/*.toml``.
"""
from .results import default_plots, ok_rows, plot_columns, write_report
from .run import check_sweep_dir, results_table, run_sweep, run_trial
from .spec import (COMMANDS, MAX_TRIALS, STATS, Sweep, Trial, builtin_sweeps, is_sweep_file, load_sweep, parse_sweep,
                   scenario_for, sweep_description, sweep_text, trials)

__all__ = ["COMMANDS", "MAX_TRIALS", "STATS", "Sweep", "Trial", "builtin_sweeps", "check_sweep_dir", "default_plots",
           "is_sweep_file", "load_sweep", "ok_rows", "parse_sweep", "plot_columns", "results_table", "run_sweep",
           "run_trial", "scenario_for", "sweep_description", "sweep_text", "trials", "write_report"]
