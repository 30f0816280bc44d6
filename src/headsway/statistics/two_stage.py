"""The two-stage reference: the constrained per-trial fits averaged per condition on the
pooling scales, subjects resampled for the intervals and p-values (percentile; a p-value
is never below 2 / (resamples + 1))."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.variants import Variant
from .contrasts import (
    _boot_ci_p,
    _condition_row,
    _contrast_row,
    contrast_weights,
)
from .coordinates import (
    Scale,
    _quantities,
    quantity_scale,
)
from .settings import PopulationSettings
from .trials import with_combinations

__all__ = ["TwoStage", "two_stage"]


@dataclass(frozen=True)
class TwoStage:
    """The simple reference: the constrained per-trial fits averaged per condition on
    each quantity's scale (:func:`quantity_scale`), subjects resampled.

    Attributes
    ----------
    variant, names
        The variant and its reported quantities.
    conditions, subjects
        In table order.
    values
        ``(n_subjects, n_conditions, n_quantities)`` each subject's mean over its trials
        in a condition, on the quantity's scale (NaN where it has none).
    boot
        ``(resamples, n_subjects)`` the resampled subjects (indices), seeded.
    """

    variant: Variant
    names: tuple[str, ...]
    conditions: tuple[tuple[str, float], ...]
    subjects: tuple[str, ...]
    values: np.ndarray
    boot: np.ndarray

    def scale(self, j: int) -> Scale:
        return quantity_scale(self.variant, self.names[j])

    def to_json_dict(self, settings: PopulationSettings) -> dict:
        """Plain data: the subjects' values (null where missing) and the resampling's
        settings (the resamples are drawn again from them)."""
        v = self.values.tolist()
        return {
            "variant": self.variant.name,
            "names": list(self.names),
            "conditions": [list(c) for c in self.conditions],
            "subjects": list(self.subjects),
            "values": [[[x if math.isfinite(x) else None for x in c] for c in s] for s in v],
            "resamples": settings.resamples,
            "seed": settings.seed,
        }

    @classmethod
    def from_json_dict(cls, d: Mapping, variant: Variant) -> TwoStage:
        values = np.array(
            [[[math.nan if x is None else x for x in c] for c in s] for s in d["values"]],
            dtype=float,
        )
        rng = np.random.default_rng(d["seed"])
        boot = rng.integers(0, len(d["subjects"]), size=(d["resamples"], len(d["subjects"])))
        conds = tuple((str(v), float(a)) for v, a in d["conditions"])
        return cls(variant, tuple(d["names"]), conds, tuple(d["subjects"]), values, boot)

    def means(self, idx: np.ndarray | None = None) -> np.ndarray:
        """``(n_conditions, n_quantities)`` condition means on the scales, over the
        subjects ``idx`` (all by default; repeated ones count as often)."""
        x = self.values if idx is None else self.values[idx]
        with np.errstate(invalid="ignore"):
            return np.nanmean(x, axis=0)

    def log_values(self, means: np.ndarray) -> np.ndarray:
        """``log x`` of condition means on the scales (minus infinity at 0)."""
        out = np.empty_like(means)
        with np.errstate(divide="ignore"):
            for j in range(len(self.names)):
                out[:, j] = np.log(self.scale(j).inv(means[:, j]))
        return out

    @cached_property
    def resampled_means(self) -> np.ndarray:
        """``(resamples, n_conditions, n_quantities)`` condition means of the resamples
        (computed once: the values, the contrasts and the cohort comparison read them)."""
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a cell nobody resampled
            return np.stack([self.means(b) for b in self.boot])

    def condition_rows(self, alpha: float) -> list[dict]:
        m, bs = self.means(), self.resampled_means
        n = np.sum(np.isfinite(self.values), axis=0)
        rows = []
        for j, q in enumerate(self.names):
            for c, (vis, amp) in enumerate(self.conditions):
                if n[c, j] == 0:
                    continue
                b = bs[:, c, j]
                lo, hi = np.quantile(b[np.isfinite(b)], [alpha / 2.0, 1.0 - alpha / 2.0])
                rows.append(
                    _condition_row(
                        q, vis, amp, m[c, j], lo, hi, int(n[c, j]), "two-stage", self.scale(j)
                    )
                )
        return rows

    def contrast_rows(self, alpha: float) -> list[dict]:
        lx = self.log_values(self.means())
        lb = np.stack([self.log_values(b) for b in self.resampled_means])
        rows = []
        for cname, w in contrast_weights(self.conditions).items():
            need = w != 0
            for j, q in enumerate(self.names):
                if not np.all(np.isfinite(lx[need, j])):  # a condition value at 0
                    rows.append(_contrast_row(q, cname, *(math.nan,) * 4, "two-stage"))
                    continue
                d = float(w[need] @ lx[need, j])
                with np.errstate(invalid="ignore"):
                    bs = lb[:, need, j] @ w[need]
                rows.append(_contrast_row(q, cname, d, *_boot_ci_p(bs, alpha), "two-stage"))
        return rows


def two_stage(
    rows: Sequence[Mapping], variant: Variant, settings: PopulationSettings = PopulationSettings()
) -> TwoStage:
    """The two-stage reference of a variant from its fit-table rows (:class:`TwoStage`)."""
    if not rows:
        raise ValueError(f"variant {variant.name!r}: no fitted trials to average")
    names = tuple(_quantities(variant))
    scales = [quantity_scale(variant, q) for q in names]
    conditions = tuple(sorted({(r["vision"], float(r["amplitude_deg"])) for r in rows}))
    subjects = tuple(sorted({str(r["subject"]) for r in rows}))
    acc = np.zeros((len(subjects), len(conditions), len(names)))
    cnt = np.zeros((len(subjects), len(conditions)))
    for r in rows:
        s = subjects.index(str(r["subject"]))
        c = conditions.index((r["vision"], float(r["amplitude_deg"])))
        x = with_combinations([r])[0]
        acc[s, c] += [float(sc.fwd(float(x[q]))) for sc, q in zip(scales, names, strict=True)]
        cnt[s, c] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        values = acc / cnt[:, :, None]
    values[cnt == 0] = np.nan
    rng = np.random.default_rng(settings.seed)
    boot = rng.integers(0, len(subjects), size=(settings.resamples, len(subjects)))
    return TwoStage(variant, names, conditions, subjects, values, boot)
