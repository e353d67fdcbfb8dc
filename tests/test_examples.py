"""The numpydoc Examples of the ten functions a user calls first run, and give what they show."""
import doctest
import importlib

import pytest

FIRST_CALLS = ["swarmmap.sim.swarm.simulate", "swarmmap.maps.stage.make_maps", "swarmmap.maps.topology.grid_persistence",
               "swarmmap.maps.segment.segment_obstacles", "swarmmap.maps.roadmap.agvd",
               "swarmmap.maps.plan.RoutePlanner.plan", "swarmmap.explore.run.explore", "swarmmap.pde.invert.invert",
               "swarmmap.field.reconstruct.reconstruct", "swarmmap.scenario.files.load_scenario"]


def _resolve(dotted: str):
    parts = dotted.split(".")
    for k in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        for name in parts[k:]:
            obj = getattr(obj, name)
        return obj
    raise ImportError(dotted)


@pytest.mark.parametrize("dotted", FIRST_CALLS)
def test_examples_run(dotted):
    func = _resolve(dotted)
    assert "Examples\n" in func.__doc__ and ">>> " in func.__doc__, f"{dotted} has no Examples section"
    tests = doctest.DocTestFinder(recurse=False).find(func, dotted)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.attempted > 0 and result.failed == 0, f"{dotted}: {result.failed} of {result.attempted} failed"


def test_a_wrong_example_fails():
    def shown():
        """
        >>> 1 + 1
        3
        """
    runner = doctest.DocTestRunner()
    for t in doctest.DocTestFinder().find(shown, "shown"):
        runner.run(t, out=lambda s: None)
    assert runner.summarize(verbose=False).failed == 1
