"""The fit's settings (``fit`` section): starts, search effort, the optimality tolerance,
and the ranges the starts are drawn from."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MAX_STARTS", "FitSettings"]


@dataclass(frozen=True)
class FitSettings:
    """Search settings.

    Attributes
    ----------
    n_starts
        Nelder-Mead starts (the variant's start values plus seeded perturbations).
    seed
        Seed of the perturbed starts.
    start_spread
        Log-normal sigma of the perturbed starts.
    max_evals_start, max_evals_restart
        Evaluation limits per Nelder-Mead run.
    max_restarts
        Nelder-Mead restarts from the best point (when ``polish`` is off).
    n_polish
        Number of best distinct Nelder-Mead results that are polished.
    nested_starts
        Starts of a warm-started (nesting) variant: the nested optimum plus
        ``nested_starts - 1`` perturbations; its best result is polished once.
    max_iter_polish
        Iteration limit of one polish (each costs ``n_free + 1`` evaluations at most).
    xatol, fatol
        Nelder-Mead tolerances (transformed parameters, cost).
    polish
        Least-squares polish of the best point.
    td_substeps
        RK4 steps per sample of the time-domain simulator (variants with theta_G).
    practical_rel_std
        A parameter whose local relative standard error exceeds this is flagged as not
        determined by the data.
    structural_rel_sv
        A singular value below this fraction of the largest marks a structurally
        non-identifiable direction.
    optimality_tol
        A fit has converged when it meets the first-order conditions of its bounds: for
        every free parameter the cosine ``c`` between the residual vector and the
        residuals' derivative along it is within this of 0 (inside its bounds), or has
        the sign of an optimum at its bound.  No move of one parameter can then lower
        ``chi^2`` by more than about ``c^2`` of it (0.25% at 0.05).  A fit that fails is
        first polished with its bounds as bounds (not through the transforms, whose
        slope vanishes on a bound), then refitted with three times the starts and
        twice the iterations, before it is ever called unconverged.
    """

    n_starts: int = 3
    seed: int = 0
    start_spread: float = 0.4
    max_evals_start: int = 150
    max_evals_restart: int = 600
    max_restarts: int = 3
    n_polish: int = 2
    nested_starts: int = 1
    max_iter_polish: int = 60
    xatol: float = 1e-7
    fatol: float = 1e-9
    polish: bool = True
    td_substeps: int = 1
    practical_rel_std: float = 0.5
    structural_rel_sv: float = 1e-6
    optimality_tol: float = 0.05

    def __post_init__(self) -> None:
        for name, lo, hi in _FIT_RANGES:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ValueError(f"{name} must be a whole number, got {v!r}")
            if v < lo:
                raise ValueError(f"{name} must be at least {lo}, got {v}")
            if v > hi:
                raise ValueError(
                    f"{name} must be at most {hi}, got {v} (a fit would run for hours)"
                )


#: Most starts a fit may be asked for (``n_starts``, ``--starts``): a variant-ii start
#: costs about 0.1 s, so the limit is a few minutes a trial.
MAX_STARTS = 1000


#: Ranges of the whole-number search settings (at least, at most).
_FIT_RANGES = (
    ("n_starts", 1, MAX_STARTS),
    ("nested_starts", 1, MAX_STARTS),
    ("n_polish", 0, MAX_STARTS),
    ("max_evals_start", 10, 100_000),
    ("max_evals_restart", 10, 100_000),
    ("max_restarts", 0, 100),
    ("max_iter_polish", 1, 10_000),
    ("td_substeps", 1, 100),
)
