"""The gradient's checkpoint spacing, chosen by timing (:class:`SpacingTuner`)."""
from __future__ import annotations

import numpy as np


class SpacingTuner:
    """Chooses the gradient's checkpoint spacing among ``options`` by timing them (as FFTW's
    planner does): each option runs a burst of BURST calls at first, then the fastest by the
    median of its latest SAMPLES times, and every RETRY calls a burst of another, since another
    job's load on the machine can change which is faster. A call is timed only after WARM calls
    in a row of the same option: keeping every state runs slowly for its first several calls
    after the gradient has kept checkpoints (docs/notes/chapter3-speed.md), and the first call of an option
    also allocates its states. The median keeps one slow or fast run, of which a shared machine's
    other jobs make many, from deciding alone. The results are the same bits at any spacing, so
    only the speed depends on it."""

    BURST, WARM, SAMPLES, RETRY = 10, 6, 3, 100

    def __init__(self, options: tuple[int, ...]):
        self.options = options
        self.seconds: dict[int, list[float]] = {o: [] for o in options}
        self.retries = 0
        self._burst: list[int] = []  # the calls left in the current burst
        self._since = 0  # calls since the last burst
        self._last, self._streak = None, 0  # the last call's option, and the calls of it in a row before

    def estimate(self, option: int) -> float:
        """The median of ``option``'s latest SAMPLES timed runs, s."""
        return float(np.median(self.seconds[option]))

    def best(self) -> int:
        """The option with the lowest :meth:`estimate`."""
        return min(self.options, key=self.estimate)

    def choose(self) -> int:
        if not self._burst:
            untried = [o for o in self.options if not self.seconds[o]]
            if untried:
                self._burst = [untried[0]] * self.BURST
            elif len(self.options) > 1 and self._since >= self.RETRY:
                others = [o for o in self.options if o != self.best()]
                self._burst = [others[self.retries % len(others)]] * self.BURST
                self.retries += 1
                self._since = 0
        return self._burst[0] if self._burst else self.best()

    def record(self, option: int, seconds: float) -> None:
        if self._burst and self._burst[0] == option:
            self._burst.pop()
        else:
            self._since += 1
        self._streak = self._streak + 1 if option == self._last else 0
        self._last = option
        if self._streak >= self.WARM:
            self.seconds[option] = (self.seconds[option] + [seconds])[-self.SAMPLES:]
