"""The paper's Table 2 (variant ii, 19 healthy elderly subjects), docs/conventions.md section 7.

Used by tests as the range of realistic parameter sets; ``theta_G_deg`` is 0.
"""

import numpy as np

PARAMS = ("K_P", "K_D", "K_PP", "K_PD", "K_G", "delay_s")
CONDITIONS = ("EC 0.5", "EC 1", "EO 0.5", "EO 1")
MEAN = {
    "K_P": (11.129, 7.1597, 8.4829, 5.5033),
    "K_D": (1.5208, 1.1701, 1.5034, 1.5213),
    "K_PP": (12.379, 6.9293, 13.583, 10.139),
    "K_PD": (3.3978, 3.7765, 2.3834, 2.4437),
    "K_G": (1.049, 0.8516, 0.90084, 0.96701),
    "delay_s": (0.060489, 0.085444, 0.036357, 0.053899),
}
STD = {
    "K_P": (10.34, 1.1701, 5.2197, 1.7324),
    "K_D": (1.465, 0.91631, 0.85115, 0.8278),
    "K_PP": (9.8733, 4.6557, 11.079, 5.3557),
    "K_PD": (3.1578, 3.0908, 1.1103, 0.85655),
    "K_G": (0.49004, 0.56258, 0.45227, 0.36248),
    "delay_s": (0.040352, 0.061062, 0.028749, 0.017607),
}


def condition(i: int) -> tuple[str, float]:
    """(vision, amplitude_deg) of condition ``i``."""
    vis, amp = CONDITIONS[i].split()
    return vis, float(amp)


def spanning_sets(n_random: int = 6, seed: int = 0, k_std: float = 2.0):
    """Parameter sets spanning Table 2: per condition the mean, each parameter at
    mean +- k std (one at a time), and random corners; clipped to small positive
    values (5% of the mean) so no gain or delay is zero or negative."""
    rng = np.random.default_rng(seed)
    out = []
    for c in range(4):
        mean = {k: MEAN[k][c] for k in PARAMS}
        std = {k: STD[k][c] for k in PARAMS}

        def clip(d, mean=mean):
            return {k: max(v, 0.05 * mean[k]) for k, v in d.items()}

        out.append((c, clip(mean)))
        for k in PARAMS:
            for sgn in (-1, 1):
                d = dict(mean)
                d[k] = mean[k] + sgn * k_std * std[k]
                out.append((c, clip(d)))
        for _ in range(n_random):
            s = rng.choice([-1.0, 1.0], size=len(PARAMS))
            out.append(
                (c, clip({k: mean[k] + s[i] * k_std * std[k] for i, k in enumerate(PARAMS)}))
            )
    return out
