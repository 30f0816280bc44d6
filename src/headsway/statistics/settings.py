"""The settings of the statistics layer, one frozen dataclass per config section
(``statistics``, ``recovery``, ``population``): here, apart from the estimators, so that
a rule reading a setting does not depend on an estimator's code."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "COMPARISONS",
    "MAX_RESAMPLES",
    "FRFStatisticsSettings",
    "PopulationSettings",
    "RecoverySettings",
    "StatisticsSettings",
]


@dataclass(frozen=True)
class StatisticsSettings:
    """The ``statistics`` section of the configuration.

    Attributes
    ----------
    alpha
        Significance level of every test (after Holm's correction where it applies).
    table2_n_se
        The Table 2 check's tolerance: a cell mean lies "within" when it is at most this
        many standard errors (std / sqrt(n)) from the paper's.
    include_unconverged
        Keep fits that did not converge or stopped at a bound in Table 2, the ANOVAs and
        the mixed models (by default they are left out, counted and listed).
    """

    alpha: float = 0.05
    table2_n_se: float = 3.0
    include_unconverged: bool = False

    def __post_init__(self) -> None:
        if not 0 < self.alpha < 1:
            raise ValueError(f"alpha must lie in (0, 1), got {self.alpha}")
        if not self.table2_n_se > 0:
            raise ValueError(f"table2_n_se must be positive, got {self.table2_n_se}")


@dataclass(frozen=True)
class RecoverySettings:
    """The ``recovery`` section: the recovery audit of synthetic cohorts.

    Attributes
    ----------
    noise_factors
        Marker-noise levels refitted, as multiples of the cohort's own (0: noiseless);
        the own level (1) is the cohort's main fits.
    variants
        Variants refitted at those levels (every variant is audited at the own level).
    max_median_rel_error, min_correlation
        A parameter is called *identifiable* when its median relative error is at most
        ``max_median_rel_error`` and its fits correlate with the truth at
        ``r >= min_correlation``.
    """

    noise_factors: tuple[float, ...] = (0.0, 3.0)
    variants: tuple[str, ...] = ("ii",)
    max_median_rel_error: float = 0.25
    min_correlation: float = 0.7

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_factors", tuple(float(f) for f in self.noise_factors))
        object.__setattr__(self, "variants", tuple(str(v) for v in self.variants))
        if any(not (math.isfinite(f) and f >= 0) for f in self.noise_factors):
            raise ValueError(f"noise_factors must be >= 0, got {list(self.noise_factors)}")
        if len(set(self.noise_factors)) != len(self.noise_factors):
            raise ValueError(f"noise_factors repeat a level: {list(self.noise_factors)}")
        if not self.max_median_rel_error > 0:
            raise ValueError("max_median_rel_error must be positive")
        if not -1 <= self.min_correlation <= 1:
            raise ValueError("min_correlation must lie in [-1, 1]")

    @property
    def refit_levels(self) -> tuple[float, ...]:
        """The levels that are refitted (the own level, 1, is the main fits)."""
        return tuple(f for f in self.noise_factors if f != 1.0)


@dataclass(frozen=True)
class PopulationSettings:
    """The ``population`` section of the configuration (:mod:`headsway.statistics.population`).

    Attributes
    ----------
    max_relinearisations
        Upper limit of the outer iterations (linearise every trial, fit the linear
        mixed model, move every trial to its posterior mode).
    tolerance
        The outer iterations stop when no condition mean moves by more than this many
        of its standard errors.
    em_iterations
        Upper limit of the EM iterations of one linear mixed-model fit.
    resamples, seed
        Subject resamples of the two-stage reference and their seed.
    dispersion
        Scale every trial's likelihood by the cohort's pooled ``chi^2 / dof`` at the
        per-trial fits (quasi-likelihood): the band noise from the record can be off by
        a common factor (on the ``clean`` twin it is about 30 times too large), and the
        pooling weighs trials by it.
    hierarchical_variants
        The variants whose trials are pooled hierarchically (10-20 s of one core each
        on the default cohort); every variant gets the two-stage reference.
    """

    hierarchical_variants: tuple[str, ...] = ("ii",)
    max_relinearisations: int = 20
    tolerance: float = 0.05
    em_iterations: int = 100
    resamples: int = 2000
    seed: int = 0
    dispersion: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "hierarchical_variants", tuple(self.hierarchical_variants))
        for k in ("max_relinearisations", "em_iterations", "resamples"):
            if int(getattr(self, k)) < 1:
                raise ValueError(f"population {k} must be >= 1, got {getattr(self, k)}")
        if not self.tolerance > 0:
            raise ValueError(f"population tolerance must be positive, got {self.tolerance}")


#: What :class:`FRFStatisticsSettings.comparisons` may name: ``vision`` (EO - EC at
#: each amplitude, paired), ``amplitude`` (1 - 0.5 deg in each vision condition,
#: paired), ``conditions`` (PERMANOVA across a cohort's conditions, within subjects),
#: ``cohorts`` (each cohort against the reference cohort per condition, unpaired, and
#: a PERMANOVA across all cohorts per condition).
COMPARISONS: tuple[str, ...] = ("vision", "amplitude", "conditions", "cohorts")


_SEGMENTS: tuple[str, ...] = ("legs", "trunk", "head", "head_trunk")


#: Most resamples per band or test: the bootstrap holds (resamples x subjects x points)
#: numbers at once (about 1 GB at this limit for 19 subjects and four segments).
MAX_RESAMPLES = 100_000


@dataclass(frozen=True)
class FRFStatisticsSettings:
    """The ``frf_statistics`` section of the configuration (the level is
    ``statistics.alpha``).

    Attributes
    ----------
    resamples
        Bootstrap resamples and permutations per band or test (``B``).
    seed
        Seed of every resampling (each result mixes in its own name).
    segments
        Segments whose PIRs form the supervector of the tests, PERMANOVA and trial scores
        (bands are given for each of them).
    comparisons
        The tests to run (:data:`COMPARISONS`).
    min_subjects
        Fewest subjects for a band or test; a smaller group gets a message instead.
    """

    resamples: int = 2000
    seed: int = 0
    segments: tuple[str, ...] = _SEGMENTS
    comparisons: tuple[str, ...] = COMPARISONS
    min_subjects: int = 3

    def __post_init__(self) -> None:
        for name in ("resamples", "seed", "min_subjects"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{name} must be an integer, got {v!r}")
        if self.resamples < 99:
            raise ValueError(f"resamples must be >= 99, got {self.resamples}")
        if self.resamples > MAX_RESAMPLES:
            raise ValueError(
                f"resamples must be at most {MAX_RESAMPLES}, got {self.resamples} (the "
                "resampled statistics are held in memory: more would exhaust it)"
            )
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if self.min_subjects < 3:
            raise ValueError(f"min_subjects must be >= 3, got {self.min_subjects}")
        for key, allowed in (("segments", _SEGMENTS), ("comparisons", COMPARISONS)):
            vals = tuple(getattr(self, key))
            bad = [v for v in vals if v not in allowed]
            if bad or not vals or len(set(vals)) != len(vals):
                raise ValueError(
                    f"{key} must be distinct entries of {list(allowed)}, got {list(vals)}"
                )
