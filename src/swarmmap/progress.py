"""Progress reporting: a rich progress bar on a terminal, nothing with ``--quiet`` or in CI."""
from __future__ import annotations

import contextlib
from typing import Callable, Iterator

ProgressFn = Callable[[str, float], None]
"""``progress(task, fraction_done)``: the library reports, the CLI decides how to show it."""


@contextlib.contextmanager
def progress_reporter(*, quiet: bool) -> Iterator[ProgressFn | None]:
    """Yield a :data:`ProgressFn` drawing rich bars on stderr, or None when quiet / not a terminal."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    if quiet or not console.is_terminal:
        yield None
        return
    tasks: dict[str, int] = {}
    with Progress(TextColumn("{task.description:<18}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), console=console, transient=False) as bar:

        def report(task: str, fraction: float) -> None:
            if task not in tasks:
                tasks[task] = bar.add_task(task, total=1.0)
            bar.update(tasks[task], completed=min(max(fraction, 0.0), 1.0))

        yield report
