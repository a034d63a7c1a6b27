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

import functools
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
    d3 = d3[:: max(1, d3.size // 200000)]  # every one is a noise draw; 2e5 of them suffice
    mad = float(np.median(np.abs(d3 - np.median(d3))))
    return 1.4826 * mad / math.sqrt(20.0)


def _design(t: np.ndarray, f: float, k: int, box: float = 0.0) -> np.ndarray:
    """Columns 1, cos, sin of the harmonics 1..k at times t; ``box`` (s): the samples are means
    over blocks of that length centred on t, so harmonic j is seen with the gain
    sinc(j f box) and the coefficients come out as those of the signal itself."""
    j = np.arange(1, k + 1)
    g = np.sinc(j * f * box) if box > 0 else np.ones(k)
    ph = (2 * math.pi * f) * np.outer(t, j)
    A = np.empty((t.size, 2 * k + 1))
    A[:, 0] = 1.0
    A[:, 1::2] = np.cos(ph) * g
    A[:, 2::2] = np.sin(ph) * g
    return A


def _rss(
    t: np.ndarray, X: np.ndarray, f: float, k: int, box: float = 0.0
) -> tuple[float, np.ndarray]:
    """Residual sum of squares and coefficients of the k-harmonic fit of X (normal equations:
    the harmonics are nearly orthogonal over whole cycles)."""
    A = _design(t, f, k, box)
    G, b = A.T @ A, A.T @ X
    coef = np.linalg.solve(G, b)
    rss = float(np.sum(X * X) - np.sum(coef * b))
    return max(rss, 0.0), coef


def refine_frequency(
    t: np.ndarray, X: np.ndarray, f0: float, k: int = 3, box: float = 0.0
) -> float:
    """f (Hz) minimising the residual of a k-harmonic fit of the columns of X (n, m) near f0
    (golden-section search over f0 ± 8 %)."""
    from scipy.optimize import minimize_scalar

    tc = t - t.mean()
    res = minimize_scalar(
        lambda f: _rss(tc, X, f, k, box)[0],
        bounds=(0.92 * f0, 1.08 * f0),
        method="bounded",
        options={"xatol": 1e-6 * f0},
    )
    return float(res.x)


@functools.lru_cache(maxsize=K_MAX + 1)
def _grid_basis(k: int) -> np.ndarray:
    """cos / sin of harmonics 1..k on :data:`_GRID` phases over one period, (GRID, 2k)."""
    ph = np.outer(np.linspace(0.0, 2 * math.pi, _GRID, endpoint=False), np.arange(1, k + 1))
    B = np.empty((_GRID, 2 * k))
    B[:, 0::2], B[:, 1::2] = np.cos(ph), np.sin(ph)
    return B


def _curve_max(coef: np.ndarray, k: int, sigma_peak: float = 0.0) -> float:
    """max |y| of the fitted curve over one period, debiased: max(P, N) of the two peak
    magnitudes is (P + N)/2 + |P − N|/2, and |P − N| of a symmetric cycle is noise alone (the
    max of two noisy peaks overstates the amplitude by about 0.56 σ of a peak); so |P − N| is
    replaced by √(max(0, (P − N)² − 2σ²)), σ = ``sigma_peak`` the noise of one peak."""
    y = coef[0] + _grid_basis(k) @ coef[1 : 2 * k + 1]
    pos, neg = float(np.max(y)), float(-np.min(y))
    d2 = (pos - neg) ** 2 - 2.0 * sigma_peak**2
    return 0.5 * (pos + neg) + 0.5 * math.sqrt(max(0.0, d2))


def choose_harmonics(
    t: np.ndarray, X: np.ndarray, f: float, rate_hz: float, box: float = 0.0
) -> int:
    """K of the fit by BIC over the columns of X (the same K for every wheel), at least
    :data:`K_MIN` where the sample rate allows."""
    kmax = max(1, min(K_MAX, int(0.4 * rate_hz / f)))
    n = X.shape[0] * X.shape[1]
    A = _design(t, f, kmax, box)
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


def fit_cycle(t: np.ndarray, x: np.ndarray, f: float, k: int, box: float = 0.0) -> CycleFit:
    """The window's fit at frequency f (Hz) with k harmonics (module docstring); ``box`` (s):
    block length of block-mean samples (:func:`_design`)."""
    tc = t - t[0]
    A = _design(tc, f, k, box)
    G, bb = A.T @ A, A.T @ x
    coef = np.linalg.solve(G, bb)
    rss = max(float(x @ x - coef @ bb), 0.0)
    n = t.size
    rms = math.sqrt(rss / max(1, n - (2 * k + 1)))
    sig_fit = rms * math.sqrt((2 * k + 1) / n)
    amp = _curve_max(coef, k, sig_fit)
    per = 1.0 / f
    ncyc = int(math.floor((tc[-1] + (t[1] - t[0])) / per + 1e-9))
    maxima = []
    for c in range(ncyc):  # each cycle on the window's own design rows (same f, k, phase)
        m = (tc >= c * per) & (tc < (c + 1) * per)
        nm = int(np.count_nonzero(m))
        if nm > 2 * k + 3:
            Am = A[m]
            cc = np.linalg.solve(Am.T @ Am, Am.T @ x[m])
            maxima.append(_curve_max(cc, k, rms * math.sqrt((2 * k + 1) / nm)))
    sig_scatter = float(np.std(maxima, ddof=1) / math.sqrt(len(maxima))) if len(maxima) > 1 else 0
    sigma = max(sig_scatter, sig_fit)
    return CycleFit(amp, sigma, k, rms, ncyc, float(coef[0]))


def welch_peak(x: np.ndarray, rate_hz: float, seg_s: float = 2.0) -> tuple[float, float]:
    """(f, σ_f) of the Welch spectrum of the columns of x (n, m), summed over the columns
    (Hann segments of ``seg_s``, half overlap), evaluated on a zoomed grid (the windowed DFT at
    41 frequencies within ±1.2 bins) around the peak of the whole record's 4× zero-padded Hann
    periodogram, refined by a parabola in log power; σ_f the scatter of the per-segment peaks
    over √(segments), at least the zoomed grid step / √12."""
    x = np.atleast_2d(x.T).T
    n = x.shape[0]
    nper = int(min(n, max(16, round(seg_s * rate_hz))))
    nfft = 1 << int(math.ceil(math.log2(4 * n)))
    spec = np.fft.rfft((x - x.mean(axis=0)) * np.hanning(n)[:, None], nfft, axis=0)
    pw = np.sum(np.abs(spec) ** 2, axis=1)
    fr = np.fft.rfftfreq(nfft, 1.0 / rate_hz)
    lo = max(1, int(0.3 / fr[1]))  # above 0.3 Hz (drift, offset)
    f_c = float(fr[lo + int(np.argmax(pw[lo:]))])
    half = 1.2 * float(fr[1])  # the record's padded bin: the peak is within it
    grid = np.linspace(f_c - half, f_c + half, 41)
    win = np.hanning(nper)
    tt = np.arange(nper) / rate_hz
    E = np.exp(-2j * math.pi * grid[:, None] * tt[None, :]) * win[None, :]
    step = max(1, nper // 2)
    starts = range(0, n - nper + 1, step)
    seg_psd = []
    for s0 in starts:
        seg = x[s0 : s0 + nper] - x[s0 : s0 + nper].mean(axis=0)
        seg_psd.append(np.sum(np.abs(E @ seg) ** 2, axis=1))

    def peak(psd: np.ndarray) -> float:
        i = int(np.argmax(psd))
        if 0 < i < psd.size - 1 and np.all(psd[i - 1 : i + 2] > 0):
            a, b, c = np.log(psd[i - 1 : i + 2])
            den = a - 2 * b + c
            d = 0.5 * (a - c) / den if den != 0 else 0.0
            return float(grid[i] + d * (grid[1] - grid[0]))
        return float(grid[i])

    fp = peak(np.mean(seg_psd, axis=0))
    segs = [peak(q) for q in seg_psd]
    floor = (grid[1] - grid[0]) / math.sqrt(12.0)
    scatter = float(np.std(segs, ddof=1) / math.sqrt(len(segs))) if len(segs) > 1 else 0.0
    return fp, math.hypot(scatter, floor)
