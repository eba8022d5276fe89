"""Small statistics for evaluation reports: a success rate's Wilson interval, a mean's
Student's t interval, and the paired comparisons of two policies on the same seeds
(exact McNemar for success, the t interval of the per-seed score difference)."""

from __future__ import annotations

import math


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval for a success rate (sound at small n and at 0 or 1)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


# Student's t at 97.5% (a two-sided 95% interval) for 1..30 degrees of freedom; beyond,
# the Cornish-Fisher expansion around the normal quantile (within 1e-3 of the table at 30).
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


def t975(df: int, z: float = 1.959964) -> float:
    if df <= len(T975):
        return T975[df - 1]
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def mean_interval(values: list[float],
                  bounds: tuple[float, float] | None = None) -> tuple[float, float]:
    """95% interval of a mean (the score's) with Student's t: at the few episodes an
    evaluation runs, the normal approximation's interval is too narrow (n = 5: by 30%).
    `bounds`: the values' own range (a score's 0..100), which no mean can leave, so the
    interval is cut to it."""
    n = len(values)
    if n == 0:
        return (0.0, 0.0)
    m = sum(values) / n
    if n == 1:
        return (m, m)
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    half = t975(n - 1) * math.sqrt(var / n)
    lo, hi = m - half, m + half
    if bounds is not None:
        lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
    return (lo, hi)


def mcnemar_exact(a_only: int, b_only: int) -> float:
    """Two-sided exact McNemar p-value: of the rollouts where exactly one of two policies
    succeeded on the same seed, `a_only` went to A and `b_only` to B; under "no difference"
    each is Binomial(a_only + b_only, 1/2). Exact, since the discordant counts at the n
    we run (tens) are far too small for the chi-square approximation."""
    if a_only < 0 or b_only < 0:
        raise ValueError(f"discordant counts must be >= 0, got {a_only} and {b_only}")
    n, k = a_only + b_only, min(a_only, b_only)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2 * tail)


def paired_difference(a: list[float], b: list[float]) -> tuple[float, tuple[float, float]]:
    """Mean of a[i] - b[i] (two policies' scores on the same seeds) with its Student's t 95%
    interval: pairing removes the seed-to-seed spread both share."""
    if len(a) != len(b):
        raise ValueError(f"paired values must match one to one, got {len(a)} and {len(b)}")
    diffs = [x - y for x, y in zip(a, b, strict=True)]
    if not diffs:
        return 0.0, (0.0, 0.0)
    return sum(diffs) / len(diffs), mean_interval(diffs)


def percentile(values: list[float], q: float) -> float:
    """Linear-interpolated percentile, q in [0, 100]."""
    if not values:
        return float("nan")
    s = sorted(values)
    k = (len(s) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)
