"""Progress of long work on the terminal (benchmarks, play, plot, record): tqdm's bars, only on a terminal.

A bar goes to standard error and only when it is a terminal (or when asked), so logs, pipes and tests
keep their output clean.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

T = TypeVar("T")


def wanted(enabled: bool | None = None) -> bool:
    """Whether to show a bar: `enabled` if given, else whether standard error is a terminal."""
    return sys.stderr.isatty() if enabled is None else enabled


def progress(
    iterable: Iterable[T], *, desc: str, total: float | None = None, unit: str = "it", enabled: bool | None = None
) -> Iterator[T]:
    """`iterable`, with a tqdm bar while it is consumed when `wanted(enabled)`."""
    if not wanted(enabled):
        yield from iterable
        return
    from tqdm import tqdm

    with tqdm(iterable, desc=desc, total=total, unit=unit, file=sys.stderr, dynamic_ncols=True) as bar:
        yield from bar


def counter(*, desc: str, unit: str = "msg", enabled: bool | None = None) -> Any:
    """A tqdm counter without a total (`.update(n)`, `.set_postfix_str`), or None when no bar is wanted."""
    if not wanted(enabled):
        return None
    from tqdm import tqdm

    return tqdm(desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True)


def seconds_bar(enabled: bool, *, total: float, desc: str) -> Any:
    """A context of a tqdm bar of seconds (set `bar.n`, then `bar.refresh()`), closed at its end.

    Its value is None when not `enabled` (the bar is shown when asked for, terminal or not: the player's
    `progress` parameter). Total and count are shown to a tenth of a second.
    """
    if not enabled:
        return contextlib.nullcontext(None)
    from tqdm import tqdm

    return tqdm(
        total=round(total, 1),
        unit="s",
        desc=desc,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}]",
    )
