"""How long work reports its progress: ``Progress(label, done, total)`` for each step, as the
command line shows it (``benchmark.cli.progress``), and :class:`Ticks`, the one adapter from the
``progress(n)`` of n more finished items (what ``core.tasks.map_tasks``, the renderer and
``run_on_sequence`` report) to it."""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[str, int, int], None]


class Ticks:
    """Finished items, counted: each call adds ``n`` and tells ``progress`` (label, done, total);
    with ``progress`` None it only counts."""

    def __init__(self, progress: Progress | None, label: str, total: int) -> None:
        self.progress, self.label, self.total, self.done = progress, label, total, 0

    def __call__(self, n: int = 1) -> None:
        self.done += n
        if self.progress:
            self.progress(self.label, self.done, self.total)

    def finish(self) -> None:
        """Report the whole as done (the last step may be one not counted in items)."""
        self.done = self.total
        if self.progress:
            self.progress(self.label, self.total, self.total)
