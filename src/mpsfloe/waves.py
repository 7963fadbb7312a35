"""Wave theory for the piston wavemaker: target waves and the paddle motion that makes them.

Pure functions of (depth h, height H, period T, g); no particles here. The paddle of a
long wave follows the depth-averaged fluid velocity of the target wave (Goring 1978):

    d xi / dt = c eta(xi, t) / (h + eta(xi, t))                                   (G1)

so its total stroke is the integral of c eta / (h + eta) over the wave.

* solitary wave (Boussinesq / Goring 1978):
      eta = H sech^2(kappa (x - c t)),  kappa = sqrt(3 H / (4 h^3)),  c = sqrt(g (h + H)),
      stroke S = 2 H / (kappa h) = sqrt(16 H h / 3)
* cnoidal wave (first-order KdV theory, e.g. Svendsen 2006, ch. 11):
      eta = eta_t + H cn^2(2 K(m) (x / L - t / T) | m)
      L = sqrt(16 m h^3 / (3 H)) K(m)
      c = sqrt(g h) [1 + H / (m h) (1 - m / 2 - 3 E(m) / (2 K(m)))],  T = L / c
      eta_t = H / m (1 - m - E / K)   (the trough, so that the mean of eta is zero)
  with K, E the complete elliptic integrals of the first and second kind of parameter m,
  found from T and H. m -> 0 gives the linear sinusoid (H / 2) cos(2 pi theta); m -> 1
  the solitary wave.
  A *single wave of cnoidal form* (the seed's experiments) is one crest of that profile,
  eta = H cn^2(2 K (t / T - 1/2) | m) for 0 <= t <= T at the paddle, zero before and after.
* regular linear waves: omega^2 = g k tanh(k h), piston transfer function (Biesel 1951)
      H / S = 2 (cosh 2kh - 1) / (sinh 2kh + 2kh) = F(kh)
* a train of cnoidal waves (regular waves with wavemaker.theory = "long_wave"): (G1) on
  the periodic profile eta_t + H cn^2(2K (x / L - t / T) | m), ramped in, along the
  paddle's periodic path (G2, CnoidalTrainMotion); for a wave of permanent form the law
  carries no net water over a period (d xi = eta ds / h with s = xi - c t)
* any transient target elevation eta(t) at the paddle, by linear theory at every
  frequency (wavemaker.theory = "linear"): the progressive wave of a piston moving as
  xi = X sin(omega t) is eta = F(kh) X cos(omega t) at its face, in phase with the paddle's
  velocity, so the velocity is
      U(omega) = G(omega) eta(omega),  G = omega / F(k h),  G(0) = sqrt(g / h)          (L1)
  for every Fourier component of eta, each with its own k from the dispersion relation;
  G tends to sqrt(g / h) = c / h as kh -> 0, the linearised Goring law (G1).
* a target elevation record at the paddle (wave = "elevation") through (L1) at every
  frequency; a linear focused group to feed it (focused_group, eq. F1: equal amplitudes
  over a band of frequencies, in phase at a chosen distance and time).
* second-order regular waves (wavemaker.order = 2; Madsen 1971): the first-order piston
  xi_1 = (S/2) sin(omega t) also sends out a *free* second harmonic, which travels at its
  own speed and beats with the wave's bound one along the tank. Adding
      xi_2 = H^2 / (32 h) (3 cosh kh / sinh^3 kh - 2 / F(kh)) sin(2 omega t)             (M1)
  cancels it, leaving the second-order Stokes wave, whose bound harmonic is
      eta_2 = k H^2 / 16 cosh kh (2 + cosh 2kh) / sinh^3 kh cos(2 (omega t - k x))      (S2)
  (valid while the Ursell number H L^2 / h^3 stays below 8 pi^2 / 3). As kh -> 0, (M1)
  tends to the second harmonic of Goring's law (G1) applied to that wave.
  (M1) is a long-wave result (wavemaker.second_order_theory = "long_wave"): beyond
  kh ~ 0.5 it falls short of the motion that cancels the free harmonic (by 19 % at
  kh = 0.69, 39 % at 0.82). The full second-order theory (second_order_theory = "full",
  the default; Schaffer 1996's superharmonic at one frequency) solves the second-order
  problem with the first-order evanescent modes. With phi_1 = Re{Phi_1 e^{-i omega t}},
  the paddle xi_1 = Re{i (S/2) e^{-i omega t}}:
      Phi_1 = sum_j c_j cosh k_j (z + h) e^{i k_j x},  k_0 = k,  k_j = i kappa_j with
      kappa_j tan(kappa_j h) = -omega^2 / g,  c_j = -omega (i S/2) sinh(k_j h) / (k_j^2 N_j),
      N_j = h / 2 + sinh(2 k_j h) / (4 k_j)                                          (W1)
  The quadratic free-surface terms force, at 2 omega on z = 0,
      F = i omega sum_mn c_m c_n cosh k_m h cosh k_n h e^{i K_mn x}
              [3 omega^4 / (2 g^2) - k_m k_n - (k_m^2 + k_n^2) / 4],  K_mn = k_m + k_n  (W2)
  answered by Phi_p = sum_mn A_mn cosh K_mn (z + h) e^{i K_mn x},
      A_mn = F_mn / (g K_mn sinh K_mn h - 4 omega^2 cosh K_mn h)
  (its (0, 0) term is the Stokes bound harmonic S2; the others die out away from the
  paddle). The paddle's second-order condition on x = 0 is
      phi_2,x = xi_2,t - xi_1 phi_1,xx                                               (W3)
  and the free progressive wave of 2 omega (wavenumber k2) vanishes when (W3), less the
  forced solution's velocity, is orthogonal to cosh k2 (z + h):
      2 i omega xi_2 sinh(k2 h) / k2 = (i S / 4) sum_j k_j^2 c_j I(k_j, k2)
                                       - sum_mn i K_mn A_mn I(K_mn, k2)              (W4)
      I(a, b) = int_{-h}^0 cosh a (z + h) cosh b (z + h) dz
              = (a sinh ah cosh bh - b cosh ah sinh bh) / (a^2 - b^2)
  with xi_2 = Re{xi_2 e^{-2 i omega t}}. It agrees with Schaffer's (1996) closed form,
  his eq. (41) for a piston, to round-off; without the evanescent modes (j = 0 only) it
  is not (M1), and both tend to (M1) as kh -> 0.
* active absorption at the paddle (wavemaker.absorption; Schaffer & Klopman 2000, whose
  long-wave form is DualSPHysics' AWAS, Altomare et al. 2017): a wave travelling towards
  the paddle, seen at its face as eta_R = eta_measured - eta_0 (eta_0 the progressive
  elevation the paddle's own motion makes there), leaves the tank through the paddle
  when the paddle moves with that wave's velocity under its crest,
      u_a = -G eta_R                                                               (A1)
  with G of (L1) at the wave's frequency (exact for a regular wave, sqrt(g / h) for a
  long wave; a wave of another frequency is partly reflected). Integrated alone, u_a
  walks the paddle away from its programme under any steady offset of the measured
  level; the drift correction keeps the displacement beyond the programme, X, with
      dX/dt = u_a - X / tau                                                        (A2)
  a high-pass of time constant tau (wavemaker.absorption_drift_s; 10 periods by default
  for regular waves) that leaves a wave's correction as it is and holds the mean
  position. A transient wave (a solitary wave) carries water, which leaves through an
  absorbing paddle only if the paddle may stay back: it gets no drift correction.
* the third-order Stokes wave of height H (Fenton 1985, eq. 14 to third order): with
  epsilon = k H / 2 and S = sech 2kh,
      k eta = epsilon cos theta + epsilon^2 B22 cos 2 theta
              + epsilon^3 B31 (cos theta - cos 3 theta)                             (S3)
      B22 = coth kh (1 + 2 S) / (2 (1 - S)),  B31 = -3 (1 + 3 S + 3 S^2 + 2 S^3) / (8 (1 - S)^3)
  (B22 is S2's; -B31 is Skjelbreia's B33, 3/8 in deep water). H is its crest-to-trough
  height exactly, while its first harmonic is H/2 (1 + epsilon^2 B31): 2.3 % below H/2
  at kh = 1.04 and a third of Miche's limit, the third harmonic making up the crest and
  trough. A gauge's height is therefore read from its record rebuilt from the first three
  harmonics (periodic_wave_height_m), not from the first harmonic alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq
from scipy.special import ellipe, ellipj, ellipk

BREAKING_H_OVER_h = 0.78   # McCowan's limit for a solitary wave in shallow water
MICHE_STEEPNESS = 0.142    # Miche's limit H/L = 0.142 tanh(k h)
SECOND_ORDER_URSELL_LIMIT = 8.0 * math.pi ** 2 / 3.0   # H L^2 / h^3 below which second order holds (Madsen 1971)


# ----------------------------------------------------------------- solitary wave

def solitary_kappa(height_m: float, depth_m: float) -> float:
    """kappa = sqrt(3 H / (4 h^3)), the decay rate of the sech^2 profile (1/m)."""
    return math.sqrt(3.0 * height_m / (4.0 * depth_m ** 3))


def solitary_celerity(height_m: float, depth_m: float, g_m_s2: float = 9.81) -> float:
    """c = sqrt(g (h + H)) (Goring 1978)."""
    return math.sqrt(g_m_s2 * (depth_m + height_m))


def solitary_elevation(x_m, t_s, height_m, depth_m, g_m_s2=9.81, x0_m=0.0):
    """eta = H sech^2(kappa (x - x0 - c t)): the crest is at x0 at t = 0."""
    k = solitary_kappa(height_m, depth_m)
    c = solitary_celerity(height_m, depth_m, g_m_s2)
    return height_m / np.cosh(k * (np.asarray(x_m) - x0_m - c * np.asarray(t_s))) ** 2


def solitary_stroke(height_m: float, depth_m: float) -> float:
    """Goring's total paddle stroke S = sqrt(16 H h / 3)."""
    return math.sqrt(16.0 * height_m * depth_m / 3.0)


# ----------------------------------------------------------------- cnoidal wave

@dataclass(frozen=True)
class Cnoidal:
    """A first-order cnoidal wave: parameter m, wavelength, celerity, trough level."""
    depth_m: float
    height_m: float
    period_s: float
    m: float
    wavelength_m: float
    celerity_m_s: float
    trough_m: float

    @property
    def K(self) -> float:
        return float(ellipk(self.m))

    def elevation(self, theta):
        """eta(theta) = eta_t + H cn^2(2 K theta | m), theta = x / L - t / T."""
        _, cn, _, _ = ellipj(2.0 * self.K * np.asarray(theta, dtype=float), self.m)
        return self.trough_m + self.height_m * cn ** 2


def cnoidal_wavelength(m: float, height_m: float, depth_m: float) -> float:
    """L = sqrt(16 m h^3 / (3 H)) K(m)."""
    return math.sqrt(16.0 * m * depth_m ** 3 / (3.0 * height_m)) * float(ellipk(m))


def cnoidal_celerity(m: float, height_m: float, depth_m: float, g_m_s2: float = 9.81) -> float:
    """c = sqrt(g h) [1 + H / (m h) (1 - m/2 - 3 E / (2 K))]."""
    K, E = float(ellipk(m)), float(ellipe(m))
    return math.sqrt(g_m_s2 * depth_m) * (1.0 + height_m / (m * depth_m) * (1.0 - 0.5 * m - 1.5 * E / K))


def cnoidal_trough(m: float, height_m: float) -> float:
    """eta_t = H / m (1 - m - E / K), the trough below still water."""
    K, E = float(ellipk(m)), float(ellipe(m))
    return height_m / m * (1.0 - m - E / K)


def cnoidal_wave(height_m: float, period_s: float, depth_m: float, g_m_s2: float = 9.81) -> Cnoidal:
    """The cnoidal wave of height H and period T in depth h: m solved from L(m) / c(m) = T.

    m is searched as m = 1 - 10^-q, q in (1e-6, 15), on the physical branch: beyond the
    shortest period the theory gives (at smaller m the celerity falls to zero and the
    period rises again, which is not a wave of this depth). Raises ValueError when T is
    shorter than that period (the wave is too short for cnoidal theory).
    """
    def period(q):
        m = 1.0 - 10.0 ** (-q)
        c = cnoidal_celerity(m, height_m, depth_m, g_m_s2)
        return cnoidal_wavelength(m, height_m, depth_m) / c if c > 0 else math.inf

    qs = np.linspace(1e-6, 15.0, 1501)
    ts = np.array([period(q) for q in qs])
    first = int(np.argmin(ts))
    if not ts[first] <= period_s <= ts[-1]:
        raise ValueError(f"no cnoidal wave of height {height_m:g} m and period {period_s:g} s in "
                         f"{depth_m:g} m of water (cnoidal periods run from {ts[first]:.3g} s)")
    i = first + int(np.flatnonzero(ts[first:] >= period_s)[0])
    q = qs[first] if i == first else brentq(lambda q: period(q) - period_s, qs[i - 1], qs[i], xtol=1e-13)
    m = 1.0 - 10.0 ** (-q)
    return Cnoidal(depth_m, height_m, period_s, m, cnoidal_wavelength(m, height_m, depth_m),
                   cnoidal_celerity(m, height_m, depth_m, g_m_s2), cnoidal_trough(m, height_m))


def sinusoidal_limit(height_m: float, period_s: float, depth_m: float, g_m_s2: float = 9.81) -> Cnoidal:
    """The m -> 0 limit of the cnoidal wave (cn -> cos): a sinusoid of height H with the
    linear wavelength; used for a single wave that is too short for cnoidal theory."""
    k = linear_wavenumber(period_s, depth_m, g_m_s2)
    length = 2.0 * math.pi / k
    return Cnoidal(depth_m, height_m, period_s, 0.0, length, length / period_s, -0.5 * height_m)


def single_cnoidal_elevation(t_s, wave: Cnoidal):
    """One crest of cnoidal form at the paddle: H cn^2(2K (t/T - 1/2) | m) on 0 <= t <= T."""
    t = np.asarray(t_s, dtype=float)
    _, cn, _, _ = ellipj(2.0 * wave.K * (t / wave.period_s - 0.5), wave.m)
    return np.where((t >= 0) & (t <= wave.period_s), wave.height_m * cn ** 2, 0.0)


# ----------------------------------------------------------------- linear waves

def linear_kh(omega_rad_s, depth_m: float, g_m_s2: float = 9.81) -> np.ndarray:
    """kh from omega^2 h / g = kh tanh(kh) for an array of omega >= 0 (0 at omega = 0):
    Newton from the larger of the shallow and deep limits."""
    x = np.atleast_1d(np.asarray(omega_rad_s, dtype=float)) ** 2 * depth_m / g_m_s2
    kh = np.maximum(x, np.sqrt(x))
    pos = kh > 0
    for _ in range(60):
        th = np.tanh(kh[pos])
        kh[pos] -= (kh[pos] * th - x[pos]) / (th + kh[pos] * (1.0 - th ** 2))
    return kh


def linear_wavenumber(period_s: float, depth_m: float, g_m_s2: float = 9.81) -> float:
    """k from omega^2 = g k tanh(k h)."""
    return float(linear_kh(2.0 * math.pi / period_s, depth_m, g_m_s2)[0]) / depth_m


def group_velocity_m_s(period_s: float, depth_m: float, g_m_s2: float = 9.81) -> float:
    """c_g = (omega / k) (1 + 2kh / sinh 2kh) / 2, linear theory (2kh capped at 700,
    where the second term is zero to round-off, against overflow)."""
    k = linear_wavenumber(period_s, depth_m, g_m_s2)
    kh2 = min(2.0 * k * depth_m, 700.0)
    return math.pi / (period_s * k) * (1.0 + kh2 / math.sinh(kh2))


def biesel_piston_ratio(k_1_m, depth_m: float):
    """H / S of a piston (Biesel 1951): 2 (cosh 2kh - 1) / (sinh 2kh + 2kh), for a k or an
    array of them (2kh capped at 700, where the ratio is 2 to round-off, against overflow)."""
    kh2 = np.minimum(2.0 * np.asarray(k_1_m, dtype=float) * depth_m, 700.0)
    return 2.0 * (np.cosh(kh2) - 1.0) / (np.sinh(kh2) + kh2)


def piston_velocity_gain(omega_rad_s, depth_m: float, g_m_s2: float = 9.81) -> np.ndarray:
    """G(omega) = omega / F(k h) of eq. (L1): the paddle velocity per unit of the
    progressive wave's elevation at the paddle; sqrt(g / h) at omega = 0."""
    omega = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    gain = np.full(omega.shape, math.sqrt(g_m_s2 / depth_m))
    w = omega[omega > 0]
    gain[omega > 0] = w / biesel_piston_ratio(linear_kh(w, depth_m, g_m_s2) / depth_m, depth_m)
    return gain


def absorption_gain_1_s(depth_m: float, period_s: float | None = None, g_m_s2: float = 9.81) -> float:
    """G of eq. (A1): omega / F(k h) at the given wave period, or sqrt(g / h) (long waves)
    without one (G at omega = 0)."""
    omega = 0.0 if period_s is None else 2.0 * math.pi / period_s
    return float(piston_velocity_gain(omega, depth_m, g_m_s2)[0])


def absorption_velocity_m_s(eta_measured_m: float, eta_target_m: float, gain_1_s: float) -> float:
    """Eq. (A1): the paddle's correction velocity that absorbs the wave travelling towards it."""
    return -gain_1_s * (eta_measured_m - eta_target_m)


def drift_corrected_absorption(u_a_m_s: float, absorbed_m: float, dt_s: float,
                               drift_s: float) -> tuple[float, float]:
    """Eq. (A2): the absorption's velocity and displacement after one step of dt_s with
    the drift correction of time constant drift_s (0: none). The displacement beyond the
    programme, X, relaxes back towards zero, dX/dt = u_a - X / drift_s: a first-order
    high-pass of the correction, so that a steady offset of the measured level (a mean
    set-up at the face, a biased still level) moves the paddle by u_a drift_s at most
    instead of without bound, while a wave of period T keeps 1 / sqrt(1 + (T / (2 pi
    drift_s))^2) of its correction (1 - 1.3e-4 at drift_s = 10 T). Returns (the velocity
    added to the programme's, X at the end of the step); the relaxation is integrated
    exactly over the step, so any drift_s > 0 is stable."""
    if drift_s <= 0.0:
        return u_a_m_s, absorbed_m + u_a_m_s * dt_s
    decay = math.exp(-dt_s / drift_s)
    new_m = absorbed_m * decay + u_a_m_s * drift_s * (1.0 - decay)
    return (new_m - absorbed_m) / dt_s, new_m


def madsen_second_stroke_m(height_m: float, k_1_m: float, depth_m: float) -> float:
    """Eq. (M1): the amplitude of the paddle's second-harmonic displacement, the
    coefficient of sin(2 omega t) beside xi_1 = (S/2) sin(omega t)."""
    kh = k_1_m * depth_m
    return height_m ** 2 / (32.0 * depth_m) * (3.0 * math.cosh(kh) / math.sinh(kh) ** 3
                                               - 2.0 / float(biesel_piston_ratio(k_1_m, depth_m)))


def evanescent_wavenumbers_1_m(omega_rad_s: float, depth_m: float, n_modes: int,
                               g_m_s2: float = 9.81) -> np.ndarray:
    """kappa_j, j = 1..n_modes, of the evanescent modes at omega: kappa tan(kappa h) =
    -omega^2 / g (eq. W1), kappa_j h = j pi - e_j with e_j in (0, pi/2) the fixed point of
    e = arctan(omega^2 h / (g (j pi - e))) (a contraction by at most 1/pi)."""
    j_pi = math.pi * np.arange(1, n_modes + 1, dtype=float)
    ah = omega_rad_s ** 2 * depth_m / g_m_s2
    e = np.arctan(ah / j_pi)
    for _ in range(60):
        e = np.arctan(ah / (j_pi - e))
    return (j_pi - e) / depth_m


def _cosh_overlap(a, b, depth_m: float):
    """I(a, b) of eq. (W4): the integral of cosh a (z + h) cosh b (z + h) over -h < z < 0,
    for complex a != b."""
    h = depth_m
    return (a * np.sinh(a * h) * np.cosh(b * h) - b * np.cosh(a * h) * np.sinh(b * h)) / (a * a - b * b)


def full_second_stroke_m(height_m: float, period_s: float, depth_m: float, n_modes: int = 200,
                         g_m_s2: float = 9.81) -> tuple[float, float]:
    """Eqs. (W1)-(W4): the paddle's second-harmonic displacement that leaves no free
    second harmonic, as the coefficients (a, b) of a sin(2 omega t) + b cos(2 omega t)
    beside xi_1 = (S/2) sin(omega t), with n_modes evanescent modes of the first-order
    solution (the sum converges as 1 / n_modes: 200 modes are within 0.05 % at kh = 0.7).
    a tends to (M1) as kh -> 0; b, the part out of phase, is under 1 % of a below kh = 0.7
    and 12 % at kh = 1."""
    h, g = depth_m, g_m_s2
    omega = 2.0 * math.pi / period_s
    k_m = np.concatenate([[linear_wavenumber(period_s, h, g)],
                          1j * evanescent_wavenumbers_1_m(omega, h, n_modes, g)]).astype(complex)
    k2 = linear_wavenumber(period_s / 2.0, h, g)
    xi_1 = 0.5j * height_m / float(biesel_piston_ratio(k_m[0].real, h))
    norm = h / 2.0 + np.sinh(2.0 * k_m * h) / (4.0 * k_m)
    c = -omega * xi_1 * np.sinh(k_m * h) / (k_m ** 2 * norm)                        # (W1)
    km, kn = np.meshgrid(k_m, k_m, indexing="ij")
    cc = np.outer(c * np.cosh(k_m * h), c * np.cosh(k_m * h))
    forcing = 1j * omega * cc * (1.5 * omega ** 4 / g ** 2 - km * kn - 0.25 * (km ** 2 + kn ** 2))   # (W2)
    k_mn = km + kn
    amp = forcing / (g * k_mn * np.sinh(k_mn * h) - 4.0 * omega ** 2 * np.cosh(k_mn * h))
    paddle = 0.5 * xi_1 * np.sum(k_m ** 2 * c * _cosh_overlap(k_m, k2, h))           # (W3)
    forced = np.sum(1j * k_mn * amp * _cosh_overlap(k_mn, k2, h))
    xi_2 = (paddle - forced) * k2 / (2j * omega * math.sinh(k2 * h))                 # (W4)
    return float(xi_2.imag), float(xi_2.real)


def stokes_bound_second_m(height_m: float, k_1_m: float, depth_m: float) -> float:
    """Eq. (S2): the amplitude of the second-order Stokes wave's bound second harmonic."""
    kh = k_1_m * depth_m
    return k_1_m * height_m ** 2 / 16.0 * math.cosh(kh) * (2.0 + math.cosh(2.0 * kh)) / math.sinh(kh) ** 3


def stokes_harmonics_m(height_m: float, k_1_m: float, depth_m: float) -> tuple[float, float, float]:
    """Eq. (S3): the amplitudes (a1, a2, a3) of the first three harmonics of the
    third-order Stokes wave of crest-to-trough height height_m (a3 in phase with a1 at
    the crest)."""
    kh = k_1_m * depth_m
    eps = 0.5 * k_1_m * height_m
    s = 1.0 / math.cosh(2.0 * kh)
    b22 = (1.0 + 2.0 * s) / (2.0 * math.tanh(kh) * (1.0 - s))
    b31 = -3.0 * (1.0 + 3.0 * s + 3.0 * s * s + 2.0 * s ** 3) / (8.0 * (1.0 - s) ** 3)
    return ((eps + eps ** 3 * b31) / k_1_m, eps ** 2 * b22 / k_1_m, -eps ** 3 * b31 / k_1_m)


def periodic_wave_height_m(t_s: np.ndarray, eta_m: np.ndarray, period_s: float, harmonics: int = 3) -> float:
    """The crest-to-trough height of a record over whole periods, rebuilt from its first
    `harmonics` harmonics (complex_amplitude at n omega): the height of its mean periodic
    wave, the third harmonic of a steep wave's crest included (eq. S3) and the particles'
    noise above it left out."""
    omega = 2.0 * math.pi / period_s
    theta = np.linspace(0.0, 2.0 * math.pi, 721)
    z = [complex_amplitude(t_s, eta_m, n * omega) for n in range(1, harmonics + 1)]
    wave = sum((zn * np.exp(1j * (n + 1) * theta)).real for n, zn in enumerate(z))
    return float(wave.max() - wave.min())


def _filtered(record: np.ndarray, dt_s: float, transfer, pad: int = 4) -> np.ndarray:
    """A record (samples every dt_s, zero before and after) with each rfft component
    multiplied by transfer(omega); padded with zeros to `pad` times its length (at
    least) so the periodic transform does not wrap."""
    n = len(record)
    size = 1 << int(math.ceil(math.log2(pad * n)))
    spectrum = np.fft.rfft(np.asarray(record, dtype=float), size)
    omega = 2.0 * math.pi * np.fft.rfftfreq(size, dt_s)
    return np.fft.irfft(spectrum * transfer(omega), size)[:n]


def linear_paddle_velocity(eta_m: np.ndarray, dt_s: float, depth_m: float, g_m_s2: float = 9.81) -> np.ndarray:
    """The paddle velocity of eq. (L1) for the target elevation at the paddle, eta_m
    sampled every dt_s."""
    return _filtered(eta_m, dt_s, lambda w: piston_velocity_gain(w, depth_m, g_m_s2))


def linear_paddle_elevation(velocity_m_s: np.ndarray, dt_s: float, depth_m: float,
                            g_m_s2: float = 9.81) -> np.ndarray:
    """The inverse of linear_paddle_velocity: the progressive elevation at the paddle that
    linear theory gives for a paddle velocity record (for checks)."""
    return linear_elevation_at(0.0, velocity_m_s, dt_s, depth_m, g_m_s2)


def linear_elevation_at(distance_m: float, velocity_m_s: np.ndarray, dt_s: float, depth_m: float,
                        g_m_s2: float = 9.81) -> np.ndarray:
    """The progressive elevation, by linear theory, at distance_m in front of a piston
    whose velocity record is velocity_m_s (every dt_s, from rest): each component
    eta(omega) = U(omega) / G(omega) at the paddle, carried by exp(-i k x) (the evanescent
    modes, confined to about a depth from the paddle, left out)."""
    return _filtered(velocity_m_s, dt_s, lambda w: np.exp(-1j * linear_kh(w, depth_m, g_m_s2) / depth_m * distance_m)
                     / piston_velocity_gain(w, depth_m, g_m_s2))


def linear_paddle(eta_at, duration_s: float, period_s: float, depth_m: float, g_m_s2: float = 9.81,
                  samples_per_period: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(t, xi) of the piston that makes the target eta_at(t) (0 <= t <= duration_s) by
    eq. (L1). Linear theory is not causal at the paddle: the motion starts one period
    before the target and ends one period after it, so the target's elevation at the
    paddle is eta_at(t - period_s) on the returned clock."""
    dt = period_s / samples_per_period
    t = np.arange(0.0, duration_s + 2.0 * period_s + 0.5 * dt, dt)
    eta = np.array([eta_at(tt - period_s) if 0.0 <= tt - period_s <= duration_s else 0.0 for tt in t])
    return t, _displacement(linear_paddle_velocity(eta, dt, depth_m, g_m_s2), dt)


def _displacement(velocity_m_s: np.ndarray, dt_s: float) -> np.ndarray:
    """The paddle displacement from rest of a velocity record (trapezoidal rule)."""
    u = velocity_m_s
    return np.concatenate([[0.0], np.cumsum(0.5 * (u[1:] + u[:-1]) * dt_s)])


def focused_group(t_s, distance_m: float, amplitude_m: float, f_min_hz: float, f_max_hz: float,
                  components: int, depth_m: float, focus_distance_m: float, focus_time_s: float,
                  g_m_s2: float = 9.81) -> np.ndarray:
    """A linear focused wave group at distance_m from the paddle: `components` equal
    amplitudes a = A / N at frequencies spread evenly over [f_min, f_max], in phase at
    the focus (distance x_f, time t_f), where they add up to the crest A:
        eta(x, t) = sum_n a cos(k_n (x - x_f) - omega_n (t - t_f))               (F1)
    with k_n from the dispersion relation. At x = 0 it is the elevation a paddle of
    wave = "elevation" is given to make the group (tapered to still water at the record's
    ends: tapered)."""
    t = np.asarray(t_s, dtype=float)
    omega = 2.0 * math.pi * np.linspace(f_min_hz, f_max_hz, components)
    k = linear_kh(omega, depth_m, g_m_s2) / depth_m
    phase = k[None, :] * (distance_m - focus_distance_m) - omega[None, :] * (t[:, None] - focus_time_s)
    return amplitude_m / components * np.cos(phase).sum(axis=1)


def tapered(t_s, eta_m, ramp_s: float) -> np.ndarray:
    """A record brought to zero at both ends by half-cosine ramps ramp_s long."""
    t = np.asarray(t_s, dtype=float)
    edge = np.minimum(t - t[0], t[-1] - t) / ramp_s
    return np.asarray(eta_m, dtype=float) * np.where(edge < 1.0, 0.5 * (1.0 - np.cos(math.pi * np.clip(edge, 0, 1))), 1.0)


def complex_amplitude(t_s: np.ndarray, eta_m: np.ndarray, omega_rad_s: float) -> complex:
    """Z = (2 / tau) integral of eta exp(-i omega t) dt over the record's span tau (the
    trapezoidal rule, phase from t = 0): eta's complex amplitude at omega, its height
    2 |Z| for a whole number of periods."""
    t = np.asarray(t_s, dtype=float)
    return complex(2.0 * np.trapezoid(np.asarray(eta_m, float) * np.exp(-1j * omega_rad_s * t), t) / (t[-1] - t[0]))


def incident_reflected_complex(t_s: np.ndarray, eta1_m: np.ndarray, eta2_m: np.ndarray, period_s: float,
                               separation_m: float, depth_m: float, g_m_s2: float = 9.81,
                               decay_1_m: float = 0.0) -> tuple[complex, complex]:
    """Complex amplitudes (I, R) at the first gauge of a regular wave from two gauges
    separation_m apart along its direction (the second further from the paddle), by the
    two-gauge method of Goda & Suzuki (1976): with Z_j the complex amplitude of gauge j at
    omega over the whole periods of the record (phase from t = 0, so windows of one record
    compare), eta = Re[(I e^(-i kappa x) + R e^(i kappa x)) e^(i omega t)] gives
    I = (Z1 e^(i kappa dl) - Z2) / (2 i sin(kappa dl)) and R = Z1 - I (x from gauge 1),
    kappa = k - i decay_1_m: each wave decays at decay_1_m along its own direction
    (0: Goda & Suzuki's undamped waves; a damping the split leaves out leaks about
    decay dl / 2 of each wave into the other). Needs k dl away from multiples of pi."""
    t = np.asarray(t_s, dtype=float)
    omega = 2.0 * math.pi / period_s
    whole = t <= t[0] + math.floor((t[-1] - t[0]) / period_s + 1e-9) * period_s
    t = t[whole]
    z1 = complex_amplitude(t, np.asarray(eta1_m, float)[whole], omega)
    z2 = complex_amplitude(t, np.asarray(eta2_m, float)[whole], omega)
    kdl = (linear_wavenumber(period_s, depth_m, g_m_s2) - 1j * decay_1_m) * separation_m
    incident = (z1 * np.exp(1j * kdl) - z2) / (2j * np.sin(kdl))
    return complex(incident), complex(z1 - incident)


def incident_reflected(t_s: np.ndarray, eta1_m: np.ndarray, eta2_m: np.ndarray, period_s: float,
                       separation_m: float, depth_m: float, g_m_s2: float = 9.81) -> tuple[float, float]:
    """Amplitudes (incident, reflected) of a regular wave by the two-gauge method
    (incident_reflected_complex)."""
    incident, reflected = incident_reflected_complex(t_s, eta1_m, eta2_m, period_s, separation_m,
                                                     depth_m, g_m_s2)
    return abs(incident), abs(reflected)


def breaking_warning(height_m: float, depth_m: float, wavelength_m: float | None) -> str | None:
    """A message when the requested wave breaks at the paddle, else None.

    Limits: H / h > 0.78 (McCowan), or H / L > 0.142 tanh(2 pi h / L) (Miche).
    """
    if height_m / depth_m > BREAKING_H_OVER_h:
        return (f"the requested wave (H/h = {height_m / depth_m:.2f}) exceeds the breaking limit "
                f"H/h = {BREAKING_H_OVER_h} and will break at the paddle")
    if wavelength_m is not None and wavelength_m > 0:
        limit = MICHE_STEEPNESS * math.tanh(2.0 * math.pi * depth_m / wavelength_m)
        if height_m / wavelength_m > limit:
            return (f"the requested wave (H/L = {height_m / wavelength_m:.3f}) is steeper than "
                    f"Miche's limit {limit:.3f} and will break at the paddle")
    return None


def ursell_warning(height_m: float, wavelength_m: float, depth_m: float, order: int) -> str | None:
    """A message when regular waves are asked for beyond the Stokes waves' range (an
    Ursell number H L^2 / h^3 above 8 pi^2 / 3, Madsen 1971), else None: with order = 2
    the second-order correction does not hold; with order 1 the wave is cnoidal, and a
    sinusoidal paddle's wave beats along the tank with the free harmonics it sheds."""
    ursell = height_m * wavelength_m ** 2 / depth_m ** 3
    if ursell < SECOND_ORDER_URSELL_LIMIT:
        return None
    what = ("order = 2: the second-order correction does not hold for this wave" if order == 2
            else "this wave is cnoidal, and a sinusoidal paddle's wave beats along the tank")
    return (f"the Ursell number H L^2/h^3 = {ursell:.1f} is above {SECOND_ORDER_URSELL_LIMIT:.1f}: {what}; "
            f"theory = \"long_wave\" makes a cnoidal train (Goring's law)")


# ----------------------------------------------------------------- paddle motions

@dataclass
class PaddleMotion:
    """A paddle displacement xi(t) (m, from rest) and velocity (m/s), held after the end."""
    time_s: np.ndarray
    displacement_m: np.ndarray
    description: str
    warning: str | None = None
    celerity_m_s: float | None = None   # of a Goring (long-wave) motion: its wave's own c

    def __post_init__(self):
        self._spline = CubicSpline(self.time_s, self.displacement_m, bc_type="clamped"
                                   if self.time_s.size > 3 else "not-a-knot")

    @property
    def stroke_m(self) -> float:
        return float(self.displacement_m[-1] - self.displacement_m[0])

    @property
    def max_speed_m_s(self) -> float:
        t = np.linspace(self.time_s[0], self.time_s[-1], 4 * self.time_s.size)
        return float(np.abs(self._spline(t, 1)).max())

    def displacement(self, t_s: float) -> float:
        t = min(max(t_s, self.time_s[0]), self.time_s[-1])
        return float(self._spline(t))

    def velocity(self, t_s: float) -> float:
        if t_s <= self.time_s[0] or t_s >= self.time_s[-1]:
            return 0.0
        return float(self._spline(t_s, 1))

    def face_elevation(self, depth_m: float, g_m_s2: float = 9.81):
        """eta_0(t) of eq. (A1), the elevation this motion makes at the paddle's face: the
        inverse of Goring's law, eta = h u / (c - u), for a long-wave motion; else linear
        theory's progressive elevation (linear_paddle_elevation) of its velocity record,
        which runs on after the paddle stops (zero once it has left)."""
        t0, t1 = float(self.time_s[0]), float(self.time_s[-1])
        dt = max(float(np.diff(self.time_s).min()), (t1 - t0) / 20000)
        t = np.arange(t0, t1 + max(1.0, 0.2 * (t1 - t0)), dt)
        u = np.where((t > t0) & (t < t1), self._spline(np.clip(t, t0, t1), 1), 0.0)
        if self.celerity_m_s is not None:
            eta = depth_m * u / (self.celerity_m_s - u)
        else:
            eta = linear_paddle_elevation(u, dt, depth_m, g_m_s2)
        return lambda t_s: float(np.interp(t_s, t, eta, left=0.0, right=0.0))


def goring_motion(eta_at, celerity_m_s: float, depth_m: float, t_end_s: float,
                  samples: int = 2001) -> tuple[np.ndarray, np.ndarray]:
    """Integrate eq. (G1) with eta given as eta_at(xi, t); returns (t, xi) samples."""
    t = np.linspace(0.0, t_end_s, samples)
    sol = solve_ivp(lambda tt, y: [celerity_m_s * eta_at(y[0], tt) / (depth_m + eta_at(y[0], tt))],
                    (0.0, t_end_s), [0.0], t_eval=t, rtol=1e-10, atol=1e-12, max_step=t_end_s / 200)
    return t, sol.y[0]


def solitary_paddle(height_m: float, depth_m: float, g_m_s2: float = 9.81,
                    extent: float = 3.8, theory: str = "auto") -> PaddleMotion:
    """The paddle for a solitary wave. theory "long_wave" (and "auto": a solitary wave is
    a long wave): Goring's law, the crest passing the mid-stroke at t0, where
    kappa (c t0 - S/2) = `extent` (sech^2(3.8) = 0.2 % of H), the motion lasting 2 t0;
    "linear": eq. (L1) for the crest's elevation at the paddle, H sech^2(kappa c (t - t0)),
    each frequency through the piston transfer function of its kh."""
    k = solitary_kappa(height_m, depth_m)
    c = solitary_celerity(height_m, depth_m, g_m_s2)
    stroke = solitary_stroke(height_m, depth_m)
    t0 = (extent / k + 0.5 * stroke) / c
    if theory == "linear":
        width_s = 2.0 * extent / (k * c)
        t, xi = linear_paddle(lambda tt: height_m / math.cosh(k * c * (tt - 0.5 * width_s)) ** 2,
                              width_s, 0.5 * width_s, depth_m, g_m_s2)
        return PaddleMotion(t, xi, f"solitary wave H = {height_m:g} m in h = {depth_m:g} m "
                            f"(linear paddle theory, stroke {xi[-1]:.4f} m)",
                            breaking_warning(height_m, depth_m, None))

    def eta(xi, t):
        return height_m / math.cosh(k * (xi - 0.5 * stroke - c * (t - t0))) ** 2

    t, xi = goring_motion(eta, c, depth_m, 2.0 * t0)
    return PaddleMotion(t, xi, f"solitary wave H = {height_m:g} m in h = {depth_m:g} m "
                        f"(long-wave paddle theory, stroke {stroke:.4f} m)",
                        breaking_warning(height_m, depth_m, None), celerity_m_s=c)


LONG_WAVE_KH = 0.5   # theory = "auto": Goring's long-wave law below this kh, linear theory above
ELEVATION_LEAD_SQRT_H_G = 5.0   # the linear paddle answers a crest this many sqrt(h / g) before it


def elevation_paddle(time_s: np.ndarray, eta_m: np.ndarray, depth_m: float, g_m_s2: float = 9.81,
                     theory: str = "auto", source: str = "a record") -> PaddleMotion:
    """The paddle for a target elevation record at the paddle (wave = "elevation"; a
    focused group, a measured record, any transient): theory "linear" (and "auto") by
    eq. (L1), each Fourier component through the piston transfer function of its own
    kh, on a grid of at most 5 ms; "long_wave" by Goring's law (G1) with c = sqrt(g h).
    The record's times are the run's (from wavemaker.start_time_s); linear theory is not
    causal, so the paddle starts to move ELEVATION_LEAD_SQRT_H_G sqrt(h/g) before the
    record's first sample, and a record that does not begin with that long a still
    stretch gets a warning, as does one that does not start and end at eta = 0. The
    motion runs on as long after the record's end."""
    t_in = np.asarray(time_s, float)
    eta_in = np.asarray(eta_m, float)
    lead = ELEVATION_LEAD_SQRT_H_G * math.sqrt(depth_m / g_m_s2)
    height = float(eta_in.max() - min(eta_in.min(), 0.0))
    notes = [breaking_warning(height, depth_m, None)]
    if abs(eta_in[0]) > 0.01 * height or abs(eta_in[-1]) > 0.01 * height:
        notes.append("the elevation record does not start and end at still water (eta = 0); "
                     "the paddle makes a step there")
    moving = np.flatnonzero(np.abs(eta_in) > 0.01 * max(height, 1e-12))
    quiet_s = t_in[moving[0]] - t_in[0] if moving.size else np.inf
    if theory == "long_wave":
        c = math.sqrt(g_m_s2 * depth_m)
        t, xi = goring_motion(lambda x, tt: float(np.interp(tt - x / c, t_in, eta_in, left=0.0, right=0.0)),
                              c, depth_m, float(t_in[-1]), samples=max(2001, 4 * t_in.size))
        return PaddleMotion(t, xi, f"elevation record {source} (long-wave paddle theory, stroke {xi[-1]:.4f} m)",
                            "; ".join(n for n in notes if n) or None, celerity_m_s=c)
    if quiet_s < lead:
        notes.append(f"the elevation record starts moving {quiet_s:.2f} s after its first sample; the linear "
                     f"paddle answers a crest up to {lead:.2f} s before it, so begin the record with that "
                     "long a still stretch (or delay it) for the paddle to make it whole")
    dt = min(float(np.median(np.diff(t_in))), 0.005)
    t = np.arange(t_in[0] - lead, t_in[-1] + lead + 0.5 * dt, dt)
    eta = np.interp(t, t_in, eta_in, left=0.0, right=0.0)
    xi = _displacement(linear_paddle_velocity(eta, dt, depth_m, g_m_s2), dt)
    keep = t >= min(0.0, t_in[0])
    return PaddleMotion(t[keep], xi[keep] - xi[keep][0],
                        f"elevation record {source} (linear paddle theory, stroke {xi[-1]:.4f} m)",
                        "; ".join(n for n in notes if n) or None)


def cnoidal_paddle(height_m: float, period_s: float, depth_m: float,
                   g_m_s2: float = 9.81, theory: str = "auto") -> PaddleMotion:
    """The paddle for a single wave of cnoidal form. theory "long_wave": eq. (G1) with eta
    the single crest at the paddle and the wave's own celerity L / T (Goring's law, which
    assumes the velocity uniform over the depth); "linear": eq. (L1), every frequency of
    the crest through the piston transfer function of its own kh (the motion starts one
    period before the crest, see linear_paddle); "auto": long_wave when kh < LONG_WAVE_KH
    at the wave's period, else linear. A period too short for cnoidal theory takes its
    m -> 0 limit, one sinusoidal crest with the linear celerity."""
    try:
        wave = cnoidal_wave(height_m, period_s, depth_m, g_m_s2)
        form = f"m = 1 - {1 - wave.m:.3g}"
        note = None
    except ValueError as exc:
        wave = sinusoidal_limit(height_m, period_s, depth_m, g_m_s2)
        form = "m -> 0, sinusoidal crest"
        note = f"{exc}; the single wave takes the sinusoidal (m -> 0) limit"
    kh = linear_wavenumber(period_s, depth_m, g_m_s2) * depth_m
    if theory == "auto":
        theory = "long_wave" if kh < LONG_WAVE_KH else "linear"
    if theory == "linear":
        t, xi = linear_paddle(lambda tt: float(single_cnoidal_elevation(tt, wave)), period_s, period_s,
                              depth_m, g_m_s2)
    else:
        t, xi = goring_motion(lambda xi, tt: float(single_cnoidal_elevation(tt, wave)),
                              wave.celerity_m_s, depth_m, period_s)
    form = f"{form}, {theory.replace('_', '-')} paddle theory at kh = {kh:.2f}"
    warning = breaking_warning(height_m, depth_m, wave.wavelength_m)
    if note:
        warning = f"{note}; {warning}" if warning else note
    return PaddleMotion(t, xi, f"single cnoidal wave H = {height_m:g} m, T = {period_s:g} s in "
                        f"h = {depth_m:g} m ({form}, L = {wave.wavelength_m:.3f} m, "
                        f"c = {wave.celerity_m_s:.3f} m/s, stroke {xi[-1]:.4f} m)", warning,
                        celerity_m_s=wave.celerity_m_s if theory == "long_wave" else None)


@dataclass
class RegularMotion:
    """Regular waves: xi = (S/2) r(t) sin(omega t) + r(t)^2 (a sin(2 omega t) +
    b cos(2 omega t)), r a half-cosine ramp from 0 to 1 over `ramp_s` (analytic, so it
    does not depend on the run's length); a = second_m and b = second_cos_m of eq. (W4),
    or a of eq. (M1) and b = 0, for order 2, else 0. bound_m: the amplitude of the bound
    second harmonic the paddle's wave carries (eq. S2; 0 for order 1)."""
    stroke_m: float
    omega_rad_s: float
    ramp_s: float
    description: str
    warning: str | None = None
    second_m: float = 0.0
    bound_m: float = 0.0
    second_cos_m: float = 0.0

    def _ramp(self, t):
        if self.ramp_s <= 0 or t >= self.ramp_s:
            return 1.0, 0.0
        a = math.pi / self.ramp_s
        return 0.5 * (1.0 - math.cos(a * t)), 0.5 * a * math.sin(a * t)

    def displacement(self, t_s: float) -> float:
        t = max(t_s, 0.0)
        r, _ = self._ramp(t)
        w = self.omega_rad_s
        return 0.5 * self.stroke_m * r * math.sin(w * t) + r * r * self._second(w * t)

    def _second(self, phase: float) -> float:
        """a sin(2 phase) + b cos(2 phase)."""
        return self.second_m * math.sin(2.0 * phase) + self.second_cos_m * math.cos(2.0 * phase)

    def _second_rate(self, phase: float) -> float:
        """d/d(phase) of a sin(2 phase) + b cos(2 phase)."""
        return 2.0 * (self.second_m * math.cos(2.0 * phase) - self.second_cos_m * math.sin(2.0 * phase))

    def _first_velocity(self, t_s: float, r: float, dr: float) -> float:
        """d/dt of the first-order part (S/2) r(t) sin(omega t)."""
        w = self.omega_rad_s
        return 0.5 * self.stroke_m * (dr * math.sin(w * t_s) + r * w * math.cos(w * t_s))

    def velocity(self, t_s: float) -> float:
        if t_s <= 0:
            return 0.0
        r, dr = self._ramp(t_s)
        w = self.omega_rad_s
        second = r * (2.0 * dr * self._second(w * t_s) + r * w * self._second_rate(w * t_s))
        return self._first_velocity(t_s, r, dr) + second

    @property
    def max_speed_m_s(self) -> float:
        ramp = math.pi / self.omega_rad_s / self.ramp_s if self.ramp_s > 0 else 0.0
        return (0.5 * self.stroke_m + 2.0 * math.hypot(self.second_m, self.second_cos_m)) * self.omega_rad_s * (1.0 + ramp)

    def face_elevation(self, depth_m: float, g_m_s2: float = 9.81):
        """eta_0(t) of eq. (A1): the progressive wave at the face, H/2 cos(omega t) (the
        first-order velocity over G(omega), in phase with it) plus, for order 2, the bound
        harmonic of eq. (S2), once the ramp is over."""
        gain = absorption_gain_1_s(depth_m, 2.0 * math.pi / self.omega_rad_s, g_m_s2)
        w = self.omega_rad_s

        def eta(t_s: float) -> float:
            if t_s <= 0:
                return 0.0
            r, dr = self._ramp(t_s)
            return self._first_velocity(t_s, r, dr) / gain + self.bound_m * r * r * math.cos(2.0 * w * t_s)
        return eta


def regular_paddle(height_m: float, period_s: float, depth_m: float, ramp_periods: float = 2.0,
                   g_m_s2: float = 9.81, order: int = 1, second_order_theory: str = "full") -> RegularMotion:
    """Regular waves of height H and period T: the stroke S from Biesel's transfer
    function, a half-cosine ramp over `ramp_periods` periods; order 2 adds the
    second-harmonic motion of the full theory (W4; second_order_theory "full") or of
    Madsen's long-wave one (M1; "long_wave"), with a warning beyond the second-order
    Stokes wave's range."""
    k = linear_wavenumber(period_s, depth_m, g_m_s2)
    wavelength = 2.0 * math.pi / k
    stroke = height_m / biesel_piston_ratio(k, depth_m)
    second, second_cos = 0.0, 0.0
    if order == 2 and second_order_theory == "full":
        second, second_cos = full_second_stroke_m(height_m, period_s, depth_m, g_m_s2=g_m_s2)
    elif order == 2:
        second = madsen_second_stroke_m(height_m, k, depth_m)
    bound = stokes_bound_second_m(height_m, k, depth_m) if order == 2 else 0.0
    warnings = [breaking_warning(height_m, depth_m, wavelength), ursell_warning(height_m, wavelength, depth_m, order)]
    text = (f"regular waves H = {height_m:g} m, T = {period_s:g} s in h = {depth_m:g} m "
            f"(L = {wavelength:.3f} m, stroke {stroke:.4f} m")
    text += (f"; second order ({second_order_theory.replace('_', '-')} theory): "
             f"{math.hypot(second, second_cos) * 1e3:.2f} mm at 2 omega)") if order == 2 else ")"
    return RegularMotion(stroke, 2.0 * math.pi / period_s, ramp_periods * period_s, text,
                         "; ".join(w for w in warnings if w) or None, second, bound, second_cos)


@dataclass
class CnoidalTrainMotion:
    """A train of cnoidal waves made by Goring's law (G1), wavemaker.wave = "regular" with
    theory = "long_wave": the paddle follows the depth-averaged velocity
    c eta(xi, t) / (h + eta(xi, t)) of the periodic cnoidal wave at its own face, less that
    velocity's mean over a period (the wave carries water; in a closed tank the paddle
    must not walk away with it), ramped in by the half-cosine r(t) over ramp_s:
        u(t) = r(t) (U(t) - U_mean),   U periodic, found on one period   (G2)
    `period` holds one period of U - U_mean (velocity_m_s) and of its integral
    (displacement_m, zero mean) on times `period_t_s`."""
    wave: Cnoidal
    period_t_s: np.ndarray
    period_velocity_m_s: np.ndarray
    mean_velocity_m_s: float
    ramp_s: float
    description: str
    warning: str | None = None

    def __post_init__(self):
        self._T = self.wave.period_s
        self._u = CubicSpline(self.period_t_s, self.period_velocity_m_s, bc_type="periodic")
        self._x = self._u.antiderivative()
        ramp_t = np.linspace(0.0, max(self.ramp_s, 1e-9), 4001)
        ramp_u = np.array([self.velocity(t) for t in ramp_t])
        self._ramp_t = ramp_t
        self._ramp_x = np.concatenate([[0.0], np.cumsum(0.5 * (ramp_u[1:] + ramp_u[:-1]) * np.diff(ramp_t))])

    def _periodic(self, t: float) -> float:
        """The integral of U - U_mean from the start of the period t lies in (periodic:
        U - U_mean has no mean)."""
        return float(self._x(t % self._T))

    def _ramp(self, t: float) -> float:
        if self.ramp_s <= 0 or t >= self.ramp_s:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * t / self.ramp_s))

    def velocity(self, t_s: float) -> float:
        if t_s <= 0:
            return 0.0
        return self._ramp(t_s) * float(self._u(t_s % self._T))

    def displacement(self, t_s: float) -> float:
        if t_s <= 0:
            return 0.0
        if t_s <= self.ramp_s:
            return float(np.interp(t_s, self._ramp_t, self._ramp_x))
        return float(self._ramp_x[-1] + self._periodic(t_s) - self._periodic(self.ramp_s))

    @property
    def stroke_m(self) -> float:
        x = self._x(np.linspace(0.0, self._T, 2001))
        return float(x.max() - x.min())

    @property
    def max_speed_m_s(self) -> float:
        return float(np.abs(self.period_velocity_m_s).max())

    def face_elevation(self, depth_m: float, g_m_s2: float = 9.81):
        """eta_0(t) of eq. (A1): Goring's law inverted, eta = h v / (c - v), with v the
        paddle's velocity plus the ramped mean it leaves out."""
        c = self.wave.celerity_m_s

        def eta(t_s: float) -> float:
            v = self.velocity(t_s) + (self._ramp(t_s) * self.mean_velocity_m_s if t_s > 0 else 0.0)
            return depth_m * v / (c - v)
        return eta


def cnoidal_train_paddle(height_m: float, period_s: float, depth_m: float, ramp_periods: float = 2.0,
                         g_m_s2: float = 9.81) -> CnoidalTrainMotion:
    """Eq. (G2): the paddle of a train of cnoidal waves of height H and period T (a cnoidal
    wave's own m, L and c from cnoidal_wave), by Goring's law on the paddle's own path:
    xi(t) is the periodic solution of d xi / dt = c eta(xi, t) / (h + eta(xi, t)) - U_mean,
    found by integrating over periods until the path closes. Raises ValueError when T is
    too short for cnoidal theory."""
    wave = cnoidal_wave(height_m, period_s, depth_m, g_m_s2)
    c, L, T, h = wave.celerity_m_s, wave.wavelength_m, period_s, depth_m

    def goring(t, xi):
        eta = float(wave.elevation(xi / L - t / T))
        return c * eta / (h + eta)

    t = np.linspace(0.0, T, 2001)
    mean, xi0 = 0.0, 0.0
    for _ in range(6):   # the path's mean velocity and mean position, to a fixed point
        sol = solve_ivp(lambda tt, y: [goring(tt, y[0]) - mean], (0.0, T), [xi0], t_eval=t,
                        rtol=1e-10, atol=1e-13, max_step=T / 400)
        xi = sol.y[0]
        u = np.array([goring(tt, x) for tt, x in zip(t, xi)])
        mean = float(np.trapezoid(u, t) / T)
        xi0 -= float(np.trapezoid(xi, t) / T)
    velocity = u - mean
    velocity[-1] = velocity[0]
    kh = linear_wavenumber(period_s, depth_m, g_m_s2) * depth_m
    text = (f"cnoidal wave train H = {height_m:g} m, T = {period_s:g} s in h = {depth_m:g} m "
            f"(m = 1 - {1 - wave.m:.3g}, L = {L:.3f} m, c = {c:.3f} m/s, long-wave paddle theory at "
            f"kh = {kh:.2f}")
    motion = CnoidalTrainMotion(wave, t, velocity, mean, ramp_periods * T, text + ")",
                                breaking_warning(height_m, depth_m, L))
    motion.description = text + f", stroke {motion.stroke_m:.4f} m)"
    return motion
