"""Progress of long renders: a bar in terminals and notebooks, quiet when piped or quick."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Optional, Union

#: A render shows its bar once it has taken this long (seconds): quick frames stay quiet.
SHOW_AFTER = 1.0

ProgressArg = Union[None, bool, Callable[[int, int], Any]]


def _in_notebook() -> bool:
    """Whether we run in a Jupyter kernel (IPython's ZMQ shell), where stderr is not a tty."""
    ipython = sys.modules.get("IPython")
    if ipython is None:
        return False
    try:
        shell = ipython.get_ipython()  # type: ignore[attr-defined]
    except Exception:
        return False
    return shell is not None and type(shell).__name__ == "ZMQInteractiveShell"


class Bar:
    """``callback(done, total)`` for the engine: draws a bar after :data:`SHOW_AFTER` seconds —
    on stderr when it is a terminal (redrawn in place), in a notebook as an updated output —
    and nothing otherwise. :meth:`close` ends the line."""

    def __init__(self, label: str = "rendering", *, force: bool = False) -> None:
        self.label = label
        self.start = time.perf_counter()
        self.force = force
        self.where: Optional[str] = None
        self.handle: Any = None

    def __call__(self, done: int, total: int) -> None:
        if total <= 0:
            return
        if self.where is None:
            if not self.force and time.perf_counter() - self.start < SHOW_AFTER:
                return
            if _in_notebook():
                self.where = "notebook"
            elif self.force or (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
                self.where = "terminal"
            else:
                self.where = "none"
        text = self._text(done, total)
        if self.where == "terminal":
            sys.stderr.write("\r" + text)
            sys.stderr.flush()
        elif self.where == "notebook":
            from IPython.display import display  # type: ignore[import-not-found]

            if self.handle is None:
                self.handle = display({"text/plain": text}, raw=True, display_id=True)
            else:
                self.handle.update({"text/plain": text}, raw=True)

    def _text(self, done: int, total: int) -> str:
        width = 30
        filled = width * done // total
        elapsed = time.perf_counter() - self.start
        return f"voxcast: {self.label} [{'#' * filled}{'.' * (width - filled)}] {100 * done // total:3d}%  {elapsed:.1f} s"

    def close(self) -> None:
        """Ends the bar's line (terminal) after the frame is done or interrupted."""
        if self.where == "terminal":
            sys.stderr.write("\n")
            sys.stderr.flush()


def callback(progress: ProgressArg, label: str = "rendering") -> Optional[Callable[[int, int], Any]]:
    """The engine's callback for a ``progress=`` argument: ``None`` (a bar when the render is
    long and someone watches), ``True`` (always a bar), ``False`` (quiet) or a callable
    ``f(done, total)`` of tiles."""
    if progress is None:
        return Bar(label)
    if progress is True:
        return Bar(label, force=True)
    if progress is False:
        return None
    if callable(progress):
        return progress
    raise TypeError(f"progress must be None, True, False or a callable f(done, total), not {type(progress).__name__}")
