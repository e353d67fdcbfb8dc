"""How a chapter-7 robot chooses where to go: the protocol every strategy of
:func:`swarmmap.explore.run.explore` follows, and the registry of ``[exploration] strategy``.

A strategy is made at the start with the first Lévy lengths (every strategy draws them, so the
random streams of a run agree up to the first move whichever strategy it uses) and the run's
options; each time step it may :meth:`~Strategy.steer` the headings and step lengths, says which
robots may move (:meth:`~Strategy.movable`), and after the move learns which were blocked
(:meth:`~Strategy.moved`), where it draws new steps. A new strategy is one class and one entry in
:data:`STRATEGIES` (and in ``ExplorationConfig.strategy``'s choices).
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .coordinated import CoordinatedFrontier, CostFrontier
from .frontier import NearestFrontier
from .levy import InformationLevy, LevyWalk


class Strategy(Protocol):
    """What :func:`~swarmmap.explore.run.explore` asks of a strategy (arrays over the robots)."""

    def steer(self, k: int, maps, xy: np.ndarray, heading: np.ndarray, step: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """Before the move of step ``k``: the headings (rad) and step lengths (m) to move by."""

    def movable(self) -> np.ndarray:
        """The robots (bool) that try to move this step."""

    def moved(self, maps, xy: np.ndarray, tried: np.ndarray, ok: np.ndarray, step: np.ndarray,
              heading: np.ndarray, rng: np.random.Generator) -> None:
        """After the move: ``xy`` where the robots are, ``tried`` where they meant to go, ``ok``
        those whose path was free; may change ``heading`` in place (new steps)."""


STRATEGIES: dict[str, type] = {"levy": LevyWalk, "mi-levy": InformationLevy, "frontier": NearestFrontier,
                               "frontier-nearest": NearestFrontier, "frontier-coordinated": CoordinatedFrontier,
                               "frontier-cost": CostFrontier}
"""``[exploration] strategy`` -> its class, made as ``cls(first_steps, exploration=, lidar=,
occupancy=, communication=, grid=, xy=)`` (each takes what it needs)."""
