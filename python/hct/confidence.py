"""Calibrated confidence of a recognition, and the "new place" decision.

A recognition has a *score* (how good its answer is: the rule's similarity, the HMM
posterior, or minus the mean z-scored distance along the matched path) and a *margin*
(how far the answer is ahead of the best other node, in the same units).
:func:`confidence` maps them to the probability that the node is right by a logistic
``1 / (1 + exp(-(a + b * margin + c * score)))`` whose ``(a, b, c)`` were fitted per
filter on the dev data (demo tours and Pepper, by ``hct eval``; the table
:data:`CALIBRATION` and docs/design.md give the fit). Its reliability is in
docs/results.md.

Example
-------
>>> confidence(0.0, 0.5, filter="sequence") < confidence(0.3, 0.5, filter="sequence")
True
>>> new_place(0.2), new_place(0.9)
(True, False)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["CALIBRATION", "NEW_PLACE_BELOW", "confidence", "fit_logistic", "new_place", "reliability"]

#: ``filter -> (a, b, c)``, fitted by ``hct eval`` (section "Sequence localisation") on the
#: demo tours and Pepper together, one fit per filter for all code kinds, with b and c held
#: >= 0 (a wider margin or a better score never lowers the confidence; unconstrained, the
#: single-frame and HMM fits put a negative weight on the margin).
CALIBRATION: dict[str | None, tuple[float, float, float]] = {
    None: (-3.731, 0.0, 8.428),
    "hmm": (0.043, 0.0, 2.410),
    "sequence": (-3.993, 3.670, 1.782),
}

#: Below this confidence no known place is likely: the frame is at a new place.
NEW_PLACE_BELOW = 0.5


def confidence(margin: float, score: float, *, filter: str | None) -> float:
    """The probability that a recognition with this margin and score is right."""
    a, b, c = CALIBRATION[filter]
    # an infinite margin (a one-node map) counts as a large one
    z = a + b * min(float(margin), 1e3) + c * float(score)
    if math.isnan(z):
        return 0.5
    # the two branches keep exp() from overflowing
    if z >= 0:
        return 1.0 / (1.0 + math.exp(-z))
    e = math.exp(z)
    return e / (1.0 + e)


def new_place(confidence: float | None, *, threshold: float = NEW_PLACE_BELOW) -> bool | None:
    """True when no known place is likely (``confidence < threshold``); None when unknown."""
    if confidence is None:
        return None
    return bool(confidence < threshold)


def fit_logistic(features, correct, *, iterations: int = 50, monotone: bool = False) -> tuple[float, ...]:
    """Maximum-likelihood ``(a, b, ...)`` of ``P(correct) = 1 / (1 + exp(-(a + b * x1 + ...)))``.

    ``features``: one row of numbers per case (or a 1-D array: one feature). Newton's
    method with a tiny ridge (1e-6) so that separable data stays finite; rows with a
    non-finite feature are left out. ``monotone``: the feature weights are held
    ``>= 0`` (the likeliest fit among those whose weights are all non-negative, over
    every subset of the features: a weight outside the subset is 0), so that a wider
    margin or a better score never lowers the confidence.

    >>> a, b = fit_logistic([0.0, 0.1, 0.2, 0.3, 0.4, 0.5], [0, 0, 1, 0, 1, 1])
    >>> b > 0
    True
    >>> fit_logistic([0.0, 0.1, 0.2, 0.3], [1, 1, 0, 0], monotone=True)[1]   # falling: held at 0
    0.0
    """
    if monotone:
        return _fit_monotone(features, correct, iterations)
    x = np.asarray(features, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    y = np.asarray(correct, dtype=np.float64)
    if x.ndim != 2 or y.shape != (len(x),) or len(x) == 0:
        raise ValueError("features (rows) and correct must have one entry per case (at least one)")
    keep = np.isfinite(x).all(axis=1)
    x, y = x[keep], y[keep]
    X = np.concatenate([np.ones((len(x), 1)), x], axis=1)
    w = np.zeros(X.shape[1])
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(X @ w, -30, 30)))
        grad = X.T @ (y - p) - 1e-6 * w
        hess = (X * (p * (1 - p))[:, None]).T @ X + 1e-6 * np.eye(X.shape[1])
        step = np.linalg.solve(hess, grad)
        w += step
        if np.abs(step).max() < 1e-10:
            break
    return tuple(float(v) for v in w)


def _fit_monotone(features, correct, iterations: int) -> tuple[float, ...]:
    import itertools

    x = np.asarray(features, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    y = np.asarray(correct, dtype=np.float64)
    k = x.shape[1]
    best, best_ll = None, -np.inf
    for r in range(k, -1, -1):
        for subset in itertools.combinations(range(k), r):
            w = fit_logistic(x[:, subset] if subset else np.zeros((len(x), 0)), y, iterations=iterations)
            if any(v < 0 for v in w[1:]):
                continue
            full = np.zeros(k + 1)
            full[0] = w[0]
            full[[1 + j for j in subset]] = w[1:]
            ll = _log_likelihood(x, y, full)
            if ll > best_ll + 1e-12:
                best, best_ll = full, ll
    return tuple(float(v) for v in best)


def _log_likelihood(x, y, w) -> float:
    keep = np.isfinite(x).all(axis=1)
    z = w[0] + x[keep] @ w[1:]
    return float(np.sum(y[keep] * z - np.logaddexp(0.0, z)))


def reliability(conf, correct, *, bins: int = 5) -> list[tuple[float, float, int, float]]:
    """Rows ``(bin low, bin high, count, fraction correct)`` of equal-width confidence bins.

    >>> reliability([0.1, 0.9, 0.95], [False, True, True], bins=2)
    [(0.0, 0.5, 1, 0.0), (0.5, 1.0, 2, 1.0)]
    """
    c = np.asarray(conf, dtype=np.float64)
    y = np.asarray(correct, dtype=bool)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.searchsorted(edges, c, side="right") - 1, 0, bins - 1)
    rows = []
    for b in range(bins):
        sel = which == b
        n = int(sel.sum())
        rows.append((float(edges[b]), float(edges[b + 1]), n, float(y[sel].mean()) if n else float("nan")))
    return rows
