"""Pseudo-random ternary sequence (PRTS) support-surface tilt stimulus.

Peterka's ternary shift register: an ``n``-stage register ``r`` with feedback vector
``fb``; each step computes ``x = (fb . r) mod 3``, shifts right ``r = [x, r[0:n-1]]``
and emits ``x`` with the value 2 mapped to -1.  The ``3**n - 1`` velocity states in
{-1, 0, +1} are antisymmetric (``x[k + L/2] = -x[k]``), so the position profile
(running sum of the velocity) has power only at odd harmonics of ``1 / (L T_state)``.

The lab's commanded profile (docs/conventions.md section 5) is built by :func:`lab_cycle` and
:func:`PRTSStimulus.commanded_profile`.  Every frequency the FRF uses is derived from
a :class:`PRTSStimulus`; no frequency list is hard-coded anywhere.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "LAB_BAND_GROUPS",
    "PRTSStimulus",
    "PiecewiseLinear",
    "deadzone",
    "lab_cycle",
    "lab_stimulus",
    "peterka242_stimulus",
    "prts_states",
]

#: The lab's 11 overlapping groups of odd-harmonic indices (1-based, inclusive).
LAB_BAND_GROUPS: tuple[tuple[int, int], ...] = (
    (1, 1),
    (2, 2),
    (3, 4),
    (4, 5),
    (5, 7),
    (6, 9),
    (8, 11),
    (10, 13),
    (12, 16),
    (16, 20),
    (20, 25),
)


def prts_states(n_stages: int, feedback: tuple[int, ...], initial: tuple[int, ...]) -> np.ndarray:
    """Velocity states of a PRTS from an ``n``-stage ternary shift register.

    Parameters
    ----------
    n_stages
        Register length ``n``; the sequence has ``3**n - 1`` states.
    feedback
        Feedback vector ``fb`` (length ``n``, integer entries, taken mod 3).
    initial
        Initial register contents (length ``n``, values in {0, 1, 2}, not all zero).

    Returns
    -------
    numpy.ndarray
        Integer array of length ``3**n - 1`` with values in {-1, 0, 1}.

    Raises
    ------
    ValueError
        If the lengths disagree or the feedback does not give a maximal-length,
        antisymmetric sequence (which a PRTS must be to have only odd harmonics).
    """
    if n_stages < 1:
        raise ValueError(f"n_stages must be >= 1, got {n_stages}")
    if len(feedback) != n_stages or len(initial) != n_stages:
        raise ValueError(
            f"feedback (length {len(feedback)}) and initial register (length "
            f"{len(initial)}) must both have n_stages = {n_stages} entries"
        )
    reg = [int(v) % 3 for v in initial]
    if not any(reg):
        raise ValueError("the initial register must not be all zeros")
    fb = [int(v) for v in feedback]
    length = 3**n_stages - 1
    out = np.empty(length, dtype=np.int64)
    seen = {tuple(reg)}
    for k in range(length):
        x = sum(f * r for f, r in zip(fb, reg, strict=True)) % 3
        reg = [x, *reg[:-1]]
        out[k] = -1 if x == 2 else x
        state = tuple(reg)
        if (state in seen) != (k == length - 1):
            raise ValueError(
                f"feedback {tuple(feedback)} with initial register {tuple(initial)} is not "
                f"maximal length: the register repeats after {k + 1} of {length} steps; "
                "choose a primitive feedback polynomial"
            )
        seen.add(state)
    half = length // 2
    if not np.array_equal(out[half:], -out[:half]):
        raise ValueError(
            f"feedback {tuple(feedback)} with initial register {tuple(initial)} does not "
            "give an antisymmetric maximal-length PRTS (x[k + L/2] != -x[k]); "
            "choose a primitive feedback polynomial"
        )
    return out


#: Largest shift register: 3^8 - 1 = 6560 states (the lab's has 4 stages, Peterka's 5).
MAX_STAGES = 8
#: Most stimulus cycles of one profile (the lab's trials have 3).
MAX_CYCLES = 100
#: Highest rate of a commanded profile (Hz).
MAX_COMMAND_FS_HZ = 10_000.0
#: Longest profile (s): a trial, not a day (its samples are held in memory).
MAX_PROFILE_S = 3600.0


@functools.lru_cache(maxsize=16)
def _states_cached(n_stages: int, feedback: tuple[int, ...], initial: tuple[int, ...]):
    # a stimulus asks for its states many times (profile, spectrum, windows); the register
    # loop is pure Python
    return prts_states(n_stages, feedback, initial)


def lab_cycle(
    states: np.ndarray, samples_per_state: int, rotate_samples: int, pp_deg: float
) -> np.ndarray:
    """One cycle of the lab's normalised position profile (docs/conventions.md section 5).

    ``xi[0] = 0``, ``xi[j]`` = sum of the first ``j`` velocity samples; scaled to 100,
    rotated left by ``rotate_samples``, shifted to start at 0, divided by its maximum and
    multiplied by ``pp_deg / 2``.  The true peak-to-peak is therefore slightly above
    ``pp_deg`` (1.0045 x for the 80-state profile), which is the lab's convention.
    """
    velocity = np.repeat(np.asarray(states, dtype=float), samples_per_state)
    xi = np.concatenate([[0.0], np.cumsum(velocity)[:-1]])
    p = xi * 100.0 / (xi.max() - xi.min())
    p = np.roll(p, -rotate_samples)
    p = p - p[0]
    p = p / p.max()
    return p * (pp_deg / 2.0)


@dataclass(frozen=True)
class PRTSStimulus:
    """A PRTS tilt stimulus as configured for an experiment.

    Attributes
    ----------
    n_stages, feedback, initial
        Shift-register definition (see :func:`prts_states`).
    state_duration_s
        Duration of one velocity state ``T_state``.
    pp_deg
        Nominal peak-to-peak amplitude of the profile, in degrees.
    n_cycles
        Number of repetitions of the cycle in a trial.
    rotate_samples
        Left rotation of the cycle at the commanding rate (the lab: 912 samples).
    command_fs_hz
        Rate of the commanded profile (the lab: 100 Hz).
    lead_zeros, tail_zeros
        Zero samples before and after the cycles in the commanded file.
    band_groups
        Groups of odd-harmonic indices (1-based, inclusive ranges) over which the FRF
        is averaged; the band centres follow from these and the cycle length.
    normalisation
        ``"lab"``: the lab's recipe (:func:`lab_cycle`, true peak-to-peak 1.0045 x
        nominal for its profile); ``"peak_to_peak"``: scaled to exactly ``pp_deg``.
    """

    n_stages: int = 4
    feedback: tuple[int, ...] = (0, 0, -1, 1)
    initial: tuple[int, ...] = (0, 0, 0, 1)
    state_duration_s: float = 0.25
    pp_deg: float = 1.0
    n_cycles: int = 3
    rotate_samples: int = 912
    command_fs_hz: float = 100.0
    lead_zeros: int = 197
    tail_zeros: int = 192
    band_groups: tuple[tuple[int, int], ...] = field(default=LAB_BAND_GROUPS)
    normalisation: str = "lab"

    def __post_init__(self) -> None:
        if self.normalisation not in ("lab", "peak_to_peak"):
            raise ValueError(
                f"normalisation must be 'lab' or 'peak_to_peak', got {self.normalisation!r}"
            )
        if self.state_duration_s <= 0 or self.command_fs_hz <= 0:
            raise ValueError("state_duration_s and command_fs_hz must be positive")
        if self.n_cycles < 1:
            raise ValueError(f"n_cycles must be >= 1, got {self.n_cycles}")
        if not np.isfinite(self.pp_deg) or self.pp_deg <= 0:
            raise ValueError(f"pp_deg must be a positive number, got {self.pp_deg}")
        sps = self.state_duration_s * self.command_fs_hz
        if abs(sps - round(sps)) > 1e-9:
            raise ValueError(
                f"state_duration_s * command_fs_hz = {sps} must be a whole number of samples"
            )
        if not self.band_groups:
            raise ValueError("band_groups must not be empty")
        for lo, hi in self.band_groups:
            if not 1 <= lo <= hi:
                raise ValueError(f"band group ({lo}, {hi}) must satisfy 1 <= lo <= hi")
        f_top = (2 * self.n_odd_harmonics - 1) / (self.n_states * self.state_duration_s)
        if f_top >= self.command_fs_hz / 2:
            raise ValueError(
                f"band group ({lo}, {hi}) reaches {f_top:g} Hz, at or above the Nyquist "
                f"frequency {self.command_fs_hz / 2:g} Hz of the commanded profile"
            )
        if not 1 <= self.n_stages <= MAX_STAGES:
            raise ValueError(
                f"n_stages must be 1..{MAX_STAGES} ({3**MAX_STAGES - 1} states), "
                f"got {self.n_stages}"
            )
        if self.n_cycles > MAX_CYCLES:
            raise ValueError(f"n_cycles must be at most {MAX_CYCLES}, got {self.n_cycles}")
        if self.command_fs_hz > MAX_COMMAND_FS_HZ:
            raise ValueError(
                f"command_fs_hz must be at most {MAX_COMMAND_FS_HZ:g} Hz, got "
                f"{self.command_fs_hz:g}"
            )
        dur = self.n_states * self.state_duration_s * self.n_cycles
        if dur > MAX_PROFILE_S:
            raise ValueError(
                f"the profile lasts {dur:g} s ({self.n_cycles} cycles of {self.n_states} "
                f"states of {self.state_duration_s:g} s): at most {MAX_PROFILE_S:g} s (a "
                "trial, not a day; state_duration_s and n_cycles set it)"
            )
        # the register itself: a wrong feedback or register length is a settings error
        # now, at start-up, not inside a job (cached: later copies cost nothing)
        _states_cached(self.n_stages, tuple(self.feedback), tuple(self.initial))

    # --- derived quantities -------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of velocity states ``L = 3**n - 1`` in one cycle."""
        return 3**self.n_stages - 1

    @property
    def samples_per_state(self) -> int:
        return round(self.state_duration_s * self.command_fs_hz)

    @property
    def period_s(self) -> float:
        """Cycle duration ``L * T_state``."""
        return self.n_states * self.state_duration_s

    @property
    def f0_hz(self) -> float:
        """Fundamental frequency ``1 / (L T_state)``."""
        return 1.0 / self.period_s

    @property
    def n_odd_harmonics(self) -> int:
        """Number of odd harmonics used by the band groups' largest index."""
        return max(hi for _, hi in self.band_groups)

    def states(self) -> np.ndarray:
        """Velocity states in {-1, 0, 1} (one cycle)."""
        return _states_cached(self.n_stages, tuple(self.feedback), tuple(self.initial)).copy()

    def odd_harmonics(self) -> np.ndarray:
        """Harmonic numbers ``1, 3, 5, ...`` of the FRF (``n_odd_harmonics`` of them)."""
        return 2 * np.arange(self.n_odd_harmonics) + 1

    def harmonic_freqs_hz(self) -> np.ndarray:
        """Stimulated frequencies (odd harmonics of ``f0``), rounded to 1e-12 Hz."""
        return np.round(self.odd_harmonics() * self.f0_hz, 12)

    def band_centres_hz(self) -> np.ndarray:
        """Band centres: mean frequency of each group of odd harmonics."""
        f = self.harmonic_freqs_hz()
        return np.round([f[lo - 1 : hi].mean() for lo, hi in self.band_groups], 12)

    def cycle(self, pp_deg: float | None = None) -> np.ndarray:
        """One cycle of the position profile at the commanding rate, in degrees.

        Starts at 0 (the platform's rest position); the lab's profile ramps from there.
        """
        pp = self.pp_deg if pp_deg is None else pp_deg
        if self.normalisation == "lab":
            return lab_cycle(self.states(), self.samples_per_state, self.rotate_samples, pp)
        v = np.repeat(np.asarray(self.states(), dtype=float), self.samples_per_state)
        xi = np.roll(np.concatenate([[0.0], np.cumsum(v)[:-1]]), -self.rotate_samples)
        xi = xi - xi[0]
        return xi * (pp / np.ptp(xi))

    def step_velocity_deg_s(self, pp_deg: float | None = None) -> float:
        """Velocity ``v`` of one state step of the profile (deg/s), after normalisation."""
        c = self.cycle(pp_deg)
        return float(np.max(np.abs(np.diff(c))) * self.command_fs_hz)

    def profile(self, pp_deg: float | None = None) -> np.ndarray:
        """``n_cycles`` cycles at the commanding rate, starting and ending at 0 (deg)."""
        c = self.cycle(pp_deg)
        return np.concatenate([np.tile(c, self.n_cycles), [0.0]])

    def commanded_profile(self, pp_deg: float | None = None) -> np.ndarray:
        """The commanded trial file: lead zeros, the cycles, tail zeros (deg)."""
        c = self.cycle(pp_deg)
        return np.concatenate(
            [np.zeros(self.lead_zeros), np.tile(c, self.n_cycles), np.zeros(self.tail_zeros)]
        )

    @property
    def commanded_onset_s(self) -> float:
        """Time of the profile's first sample in the commanded file."""
        return self.lead_zeros / self.command_fs_hz

    def as_function(self, onset_s: float, pp_deg: float | None = None) -> PiecewiseLinear:
        """The ideal stimulus as a continuous function of time, starting at ``onset_s``.

        The profile is piecewise linear between the commanded samples (the velocity is
        piecewise constant), zero before the onset and after the last cycle.
        """
        p = self.profile(pp_deg)
        t = onset_s + np.arange(p.size) / self.command_fs_hz
        return PiecewiseLinear(t, p)

    def with_amplitude(self, pp_deg: float) -> PRTSStimulus:
        from dataclasses import replace

        return replace(self, pp_deg=float(pp_deg))


def lab_stimulus(pp_deg: float = 1.0) -> PRTSStimulus:
    """The lab's 80-state, 20 s cycle tilt stimulus (3 cycles, 6389 commanded samples)."""
    return PRTSStimulus(pp_deg=pp_deg)


def peterka242_stimulus(pp_deg: float = 1.0, state_duration_s: float = 0.25) -> PRTSStimulus:
    """Peterka's 242-state sequence (n = 5, 60.5 s cycle at 0.25 s per state)."""
    return PRTSStimulus(
        n_stages=5,
        feedback=(0, 0, 1, -1, -1),
        initial=(2, 0, 2, 0, 2),
        state_duration_s=state_duration_s,
        pp_deg=pp_deg,
        n_cycles=6,
        rotate_samples=0,
        lead_zeros=0,
        tail_zeros=0,
        band_groups=LAB_BAND_GROUPS,
        normalisation="peak_to_peak",
    )


@dataclass(frozen=True)
class PiecewiseLinear:
    """A continuous piecewise-linear signal, constant (at its end values) outside its knots.

    Attributes
    ----------
    t_s
        Knot times, strictly increasing.
    y
        Values at the knots.
    """

    t_s: np.ndarray
    y: np.ndarray

    def __call__(self, t_s: np.ndarray) -> np.ndarray:
        return np.interp(t_s, self.t_s, self.y, left=self.y[0], right=self.y[-1])

    def slopes(self) -> np.ndarray:
        return np.diff(self.y) / np.diff(self.t_s)

    def deadzone_integral(self, threshold: float) -> PiecewiseLinear:
        """``a_hat(t) = integral dz(d a / dt, threshold) dt`` from the first knot (eq. 6).

        Exact for a piecewise-linear signal: each segment's slope goes through the
        dead zone ``dz`` (eq. 5) and is integrated over that same segment.
        """
        inc = deadzone(self.slopes(), threshold) * np.diff(self.t_s)
        return PiecewiseLinear(self.t_s, self.y[0] + np.concatenate([[0.0], np.cumsum(inc)]))

    def minus(self, other: PiecewiseLinear) -> PiecewiseLinear:
        """Pointwise difference, assuming both share the same knots."""
        if not np.array_equal(self.t_s, other.t_s):
            raise ValueError("piecewise-linear signals must share their knots to subtract")
        return PiecewiseLinear(self.t_s, self.y - other.y)


def deadzone(v: np.ndarray | float, threshold: float) -> np.ndarray:
    """Dead-zone nonlinearity (eq. 5): ``v + th`` below ``-th``, 0 inside, ``v - th`` above."""
    v = np.asarray(v, dtype=float)
    return np.sign(v) * np.maximum(np.abs(v) - threshold, 0.0)
