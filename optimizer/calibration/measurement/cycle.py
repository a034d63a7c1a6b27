"""The settled cycle of one window: a harmonic fit, its max |θ| without noise bias, and the
Welch frequency.

A raw max over noisy samples overstates the amplitude by about 2–3 σ of the noise; the fit
θ(t) ≈ c0 + Σ_k (a_k cos 2πkft + b_k sin 2πkft), k = 1..K, averages the noise over the window,
and its max |θ| over one period, debiased for the choice between the two peaks
(:func:`_curve_max`), is the amplitude. f is refined by least squares (common to the
wheels), K chosen by BIC but at least :data:`K_MIN` (a truncated series overshoots a flat-topped
peak: +0.003° at K = 3, +0.001° at 5, ≤ 0.0002° from 11 on, measured on noise-free model
cycles), at most up to 0.4 of the sample rate. σ of the amplitude: the larger of two
estimates of the same noise, the cycle-to-cycle scatter of the per-cycle maxima (same f and K)
over √(cycles) and the fit's noise at the peak (residual rms · √((2K+1)/N)); the scatter also
carries real cycle-to-cycle variation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CycleFit",
    "fit_cycle",
    "noise_sigma",
    "refine_frequency",
    "welch_peak",
]

#: Largest and smallest harmonic order of the fit (module docstring).
K_MAX = 15
K_MIN = 11
#: Points per period where the fitted curve's max is taken.
_GRID = 2048


@dataclass(frozen=True)
class CycleFit:
    """Fit of one window of one wheel: amplitude max|θ| (deg) ± sigma (deg), harmonics K,
    residual rms (deg), cycles in the window, DC term (deg)."""

    amplitude: float
    sigma: float
    harmonics: int
    residual_rms: float
    cycles: int
    dc: float


def noise_sigma(x: np.ndarray) -> float:
    """Sensor noise σ (the signal's unit) from the MAD of third differences: a shimmy cycle
    sampled at ≥ 10 samples per period hardly enters them; white noise does with variance 20σ²."""
    if x.size < 8:
        return 0.0
    d3 = np.diff(x, 3)
    mad = float(np.median(np.abs(d3 - np.median(d3))))
    return 1.4826 * mad / math.sqrt(20.0)


def _design(t: np.ndarray, f: float, k: int) -> np.ndarray:
    w = 2 * math.pi * f * t
    cols = [np.ones_like(t)]
    for j in range(1, k + 1):
        cols += [np.cos(j * w), np.sin(j * w)]
    return np.column_stack(cols)


def _rss(t: np.ndarray, X: np.ndarray, f: float, k: int) -> tuple[float, np.ndarray]:
    """Residual sum of squares and coefficients of the k-harmonic fit of X (normal equations:
    the harmonics are nearly orthogonal over whole cycles)."""
    A = _design(t, f, k)
    G, b = A.T @ A, A.T @ X
    coef = np.linalg.solve(G, b)
    rss = float(np.sum(X * X) - np.sum(coef * b))
    return max(rss, 0.0), coef


def refine_frequency(t: np.ndarray, X: np.ndarray, f0: float, k: int = 3) -> float:
    """f (Hz) minimising the residual of a k-harmonic fit of the columns of X (n, m) near f0
    (golden-section search over f0 ± 8 %)."""
    from scipy.optimize import minimize_scalar

    tc = t - t.mean()
    res = minimize_scalar(
        lambda f: _rss(tc, X, f, k)[0],
        bounds=(0.92 * f0, 1.08 * f0),
        method="bounded",
        options={"xatol": 1e-6 * f0},
    )
    return float(res.x)


def _curve_max(coef: np.ndarray, k: int, sigma_peak: float = 0.0) -> float:
    """max |y| of the fitted curve over one period, debiased: max(P, N) of the two peak
    magnitudes is (P + N)/2 + |P − N|/2, and |P − N| of a symmetric cycle is noise alone (the
    max of two noisy peaks overstates the amplitude by about 0.56 σ of a peak); so |P − N| is
    replaced by √(max(0, (P − N)² − 2σ²)), σ = ``sigma_peak`` the noise of one peak."""
    ph = np.linspace(0.0, 2 * math.pi, _GRID, endpoint=False)
    y = np.full_like(ph, coef[0])
    for j in range(1, k + 1):
        y += coef[2 * j - 1] * np.cos(j * ph) + coef[2 * j] * np.sin(j * ph)
    pos, neg = float(np.max(y)), float(-np.min(y))
    d2 = (pos - neg) ** 2 - 2.0 * sigma_peak**2
    return 0.5 * (pos + neg) + 0.5 * math.sqrt(max(0.0, d2))


def choose_harmonics(t: np.ndarray, X: np.ndarray, f: float, rate_hz: float) -> int:
    """K of the fit by BIC over the columns of X (the same K for every wheel), at least
    :data:`K_MIN` where the sample rate allows."""
    kmax = max(1, min(K_MAX, int(0.4 * rate_hz / f)))
    n = X.shape[0] * X.shape[1]
    A = _design(t, f, kmax)
    G, b = A.T @ A, A.T @ X
    xx = float(np.sum(X * X))
    best, best_k = math.inf, 1
    for k in range(1, kmax + 1):
        p = 2 * k + 1
        coef = np.linalg.solve(G[:p, :p], b[:p])
        rss = max(xx - float(np.sum(coef * b[:p])), 1e-300)
        bic = n * math.log(rss / n) + X.shape[1] * p * math.log(n)
        if bic < best:
            best, best_k = bic, k
    return max(best_k, min(K_MIN, kmax))


def fit_cycle(t: np.ndarray, x: np.ndarray, f: float, k: int) -> CycleFit:
    """The window's fit at frequency f (Hz) with k harmonics (module docstring)."""
    tc = t - t[0]
    rss, coef = _rss(tc, x, f, k)
    n = t.size
    rms = math.sqrt(rss / max(1, n - (2 * k + 1)))
    sig_fit = rms * math.sqrt((2 * k + 1) / n)
    amp = _curve_max(coef, k, sig_fit)
    per = 1.0 / f
    ncyc = int(math.floor((tc[-1] + (t[1] - t[0])) / per + 1e-9))
    maxima = []
    for c in range(ncyc):
        m = (tc >= c * per) & (tc < (c + 1) * per)
        nm = int(np.count_nonzero(m))
        if nm > 2 * k + 3:
            _, cc = _rss(tc[m], x[m], f, k)
            maxima.append(_curve_max(cc, k, rms * math.sqrt((2 * k + 1) / nm)))
    sig_scatter = float(np.std(maxima, ddof=1) / math.sqrt(len(maxima))) if len(maxima) > 1 else 0
    sigma = max(sig_scatter, sig_fit)
    return CycleFit(amp, sigma, k, rms, ncyc, float(coef[0]))


def welch_peak(x: np.ndarray, rate_hz: float, seg_s: float = 2.0) -> tuple[float, float]:
    """(f, σ_f) of the Welch spectrum of the columns of x (n, m), summed over the
    columns: the peak refined by a parabola in log power on a 128× zero-padded grid; σ_f the
    scatter of the per-segment peaks over √(segments), at least the grid step / √12."""
    from scipy.signal import welch

    x = np.atleast_2d(x.T).T
    n = x.shape[0]
    nper = int(min(n, max(16, round(seg_s * rate_hz))))
    nfft = 128 * nper
    f, p = welch(x, fs=rate_hz, nperseg=nper, noverlap=nper // 2, nfft=nfft, axis=0)
    ptot = p.sum(axis=1)

    def peak(psd: np.ndarray) -> float:
        lo = max(1, int(0.3 / (f[1] - f[0])))  # above 0.3 Hz (drift, offset)
        i = lo + int(np.argmax(psd[lo:]))
        if 0 < i < psd.size - 1 and np.all(psd[i - 1 : i + 2] > 0):
            a, b, c = np.log(psd[i - 1 : i + 2])
            den = a - 2 * b + c
            d = 0.5 * (a - c) / den if den != 0 else 0.0
            return float(f[i] + d * (f[1] - f[0]))
        return float(f[i])

    fp = peak(ptot)
    step = nper // 2
    segs = []
    for s in range(0, n - nper + 1, step):
        fs_, ps_ = welch(x[s : s + nper], fs=rate_hz, nperseg=nper, nfft=nfft, axis=0)
        segs.append(peak(ps_.sum(axis=1)))
    grid = (f[1] - f[0]) / math.sqrt(12.0)
    scatter = float(np.std(segs, ddof=1) / math.sqrt(len(segs))) if len(segs) > 1 else 0.0
    return fp, math.hypot(scatter, grid)
