"""Progress bars that keep a log readable.

On a terminal a live ``tqdm`` bar; when stderr is not a terminal (a log file, a pipe, CI), no
carriage-return updates at all, only one line when the bar closes.
"""

import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

from tqdm import tqdm


class _LogBar:
    """The part of ``tqdm``'s interface the commands use, reported in one line at the end."""

    def __init__(self, total: float, initial: float = 0, desc: str = "", unit: str = "it"):
        self.total, self.n, self.desc, self.unit = total, initial, desc, unit
        self._started = time.perf_counter()

    def update(self, n: float = 1) -> None:
        self.n += n

    def close(self) -> None:
        elapsed = time.perf_counter() - self._started
        print(f"{self.desc}: {self.n:g}/{self.total:g} {self.unit} in {elapsed:.1f} s",
              file=sys.stderr)


@contextmanager
def progress_bar(*, total: float, desc: str, unit: str, disable: bool = False,
                 initial: float = 0, **live_options) -> Iterator:
    """A progress bar over ``total`` units: live on a terminal, one closing line otherwise.

    ``live_options`` (``delay``, ``leave``) apply to the live bar only.
    """
    if disable:
        with tqdm(total=total, disable=True) as bar:
            yield bar
    elif sys.stderr.isatty():
        with tqdm(total=total, initial=initial, desc=desc, unit=unit, **live_options) as bar:
            yield bar
    else:
        bar = _LogBar(total, initial, desc, unit)
        try:
            yield bar
        finally:
            bar.close()
