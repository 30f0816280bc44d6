"""A raw file's time column: is it in seconds (the rate and the record's length in a
plausible range), and what to tell a user whose record is in another unit or too short."""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "MAX_RECORD_S",
    "MIN_RECORD_S",
    "TIME_RATE_RANGE_HZ",
    "check_time_unit",
    "short_record_hint",
]


#: Sampling rates of a motion-capture record with its time in seconds (Hz).
TIME_RATE_RANGE_HZ = (10.0, 10_000.0)


#: Longest plausible record (s): a trial, not a day.
MAX_RECORD_S = 3600.0


#: Shortest plausible record of a whole trial (s): a stimulus cycle lasts 20-60 s.
MIN_RECORD_S = 10.0


#: What a time column in another unit looks like: its factor to seconds.
_TIME_UNITS = (("ms", 1e-3), ("us", 1e-6), ("minutes", 60.0))


def _rate_and_span(t: np.ndarray) -> tuple[float, float, float]:
    from ..numerics.core import median

    step = float(median(np.diff(t)))
    return step, (1.0 / step if step > 0 else math.inf), float(t[-1] - t[0])


def _other_unit(rate: float, span: float, whole: bool = True) -> str | None:
    """The time unit (ms, us, minutes) in which a column of this rate and span would be a
    trial's: a rate of a motion-capture system over a trial's duration (over at most that,
    for the first rows of a record: ``whole`` False)."""
    lo, hi = TIME_RATE_RANGE_HZ
    shortest = MIN_RECORD_S if whole else 0.0
    for unit, factor in _TIME_UNITS:
        if lo <= rate / factor <= hi and shortest <= span * factor <= MAX_RECORD_S:
            return unit
    return None


def check_time_unit(src: str, t: np.ndarray, whole: bool = True) -> None:
    """A time column in ms (or us, or minutes at a high rate) is a unit error, not missing
    data: without this a ms column reads as 10 s steps and every marker seems missing.

    ``whole``: ``t`` is the whole record, not its first rows (whose span says less).

    Raises
    ------
    ValueError
        Naming ``src``, the median step, the rate and span it gives, and the unit that
        would make them a recording's.
    """
    if t.size < 2:
        return
    step, rate, span = _rate_and_span(t)
    lo, hi = TIME_RATE_RANGE_HZ
    if not (lo <= rate <= hi) or span > MAX_RECORD_S:
        unit = _other_unit(rate, span, whole)
        hint = f" (time in {unit}?)" if unit else ""
        raise ValueError(
            f"{src}: time_s is not in seconds{hint}: its median step {step:g} gives "
            f"{rate:g} samples a second over {span:g} s; expected a rate of {lo:g}-{hi:g} Hz "
            f"over at most {MAX_RECORD_S:g} s: convert the time column to seconds"
        )


def short_record_hint(t: np.ndarray) -> str:
    """For a record shorter than a trial: the unit its times look like, as a clause of
    a message (``""`` if none does): a minutes column at 100 Hz reads as a 1 s record."""
    if t.size < 2:
        return ""
    _, rate, span = _rate_and_span(t)
    unit = _other_unit(rate, span)
    if unit is None:
        return ""
    factor = dict(_TIME_UNITS)[unit]
    return (
        f"; its times look like {unit} ({span * factor:.4g} s at {rate / factor:.4g} Hz): "
        "convert the time column to seconds"
    )
