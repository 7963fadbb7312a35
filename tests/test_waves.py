"""Wave theory of the paddle (mpsfloe.waves) against closed-form results."""
import math

import numpy as np
import pytest
from scipy.integrate import quad

from mpsfloe import waves


def test_goring_stroke_of_the_solitary_paddle():
    for H, h in [(0.06, 0.2), (0.02, 0.5), (0.1, 0.3)]:
        motion = waves.solitary_paddle(H, h)
        # the motion is cut where sech^2 = 0.2 %: tanh(3.8) = 0.999 of the full stroke
        assert motion.stroke_m == pytest.approx(math.sqrt(16 * H * h / 3), rel=2e-3)
        assert motion.velocity(0.0) == 0.0 and motion.velocity(motion.time_s[-1] + 1) == 0.0
        # the paddle moves with the wave's depth-averaged velocity c eta / (h + eta) at mid-stroke
        t_mid = 0.5 * motion.time_s[-1]
        c = waves.solitary_celerity(H, h)
        assert motion.velocity(t_mid) == pytest.approx(c * H / (h + H), rel=1e-3)


def test_cnoidal_period_and_stroke_integral():
    H, T, h = 0.04, 2.0, 0.2
    wave = waves.cnoidal_wave(H, T, h)
    assert wave.wavelength_m / wave.celerity_m_s == pytest.approx(T, rel=1e-9)
    # the mean of eta over a wavelength is zero (the trough level is right)
    theta = np.linspace(0, 1, 20001)
    assert abs(np.trapezoid(wave.elevation(theta), theta)) < 1e-6 * H
    assert wave.elevation(0.0) - wave.elevation(0.5) == pytest.approx(H, rel=1e-9)
    motion = waves.cnoidal_paddle(H, T, h)

    def flux(t):
        eta = float(waves.single_cnoidal_elevation(t, wave))
        return wave.celerity_m_s * eta / (h + eta)

    stroke, _ = quad(flux, 0.0, T, limit=200)
    assert motion.stroke_m == pytest.approx(stroke, rel=1e-6)


def test_cnoidal_tends_to_the_sinusoid_as_m_goes_to_zero():
    H = 0.01
    m = 1e-6
    wave = waves.Cnoidal(0.5, H, 1.0, m, 1.0, 1.0, waves.cnoidal_trough(m, H))
    theta = np.linspace(0, 1, 101)
    assert np.abs(wave.elevation(theta) - 0.5 * H * np.cos(2 * np.pi * theta)).max() < 1e-5 * H


def test_cnoidal_tends_to_the_solitary_wave_as_m_goes_to_one():
    H, h = 0.05, 0.2
    m = 1.0 - 1e-14
    length = waves.cnoidal_wavelength(m, H, h)
    wave = waves.Cnoidal(h, H, 1.0, m, length, 1.0, waves.cnoidal_trough(m, H))
    x = np.linspace(-1.0, 1.0, 201)
    solitary = waves.solitary_elevation(x, 0.0, H, h)
    # the shape above the trough is the solitary wave; the trough itself vanishes like -H / K
    assert np.abs(wave.elevation(x / length) - wave.trough_m - solitary).max() < 1e-3 * H
    assert wave.trough_m == pytest.approx(-H / wave.K, rel=0.1)
    # the celerity approaches the solitary wave's first-order sqrt(g h) (1 + H / 2h) from
    # below, the gap closing like (H / h) 3 / (2 K) (K grows only like ln(4 / sqrt(1 - m)))
    c_limit = math.sqrt(9.81 * h) * (1 + H / (2 * h))
    gaps = [c_limit - waves.cnoidal_celerity(1 - 10.0 ** -q, H, h) for q in (4, 8, 14)]
    assert gaps[0] > gaps[1] > gaps[2] > 0
    assert gaps[2] < math.sqrt(9.81 * h) * H / h * 1.5 / wave.K * 1.01


def test_short_single_wave_takes_the_sinusoidal_limit():
    motion = waves.cnoidal_paddle(0.21, 1.0, 0.5, theory="long_wave")   # the seed's spilling case: no cnoidal m
    assert "sinusoidal" in motion.description and motion.warning
    k = waves.linear_wavenumber(1.0, 0.5)
    c = 2 * math.pi / k / 1.0
    stroke, _ = quad(lambda t: c * 0.21 * math.sin(math.pi * t) ** 2
                     / (0.5 + 0.21 * math.sin(math.pi * t) ** 2), 0, 1)
    assert motion.stroke_m == pytest.approx(stroke, rel=1e-6)


def test_linear_dispersion_and_biesel_limits():
    for T, h in [(1.0, 0.5), (2.0, 0.2), (5.0, 10.0)]:
        k = waves.linear_wavenumber(T, h)
        assert 9.81 * k * math.tanh(k * h) == pytest.approx((2 * math.pi / T) ** 2, rel=1e-12)
    assert waves.biesel_piston_ratio(50.0, 1.0) == pytest.approx(2.0, rel=1e-9)     # deep water
    assert waves.biesel_piston_ratio(1e-3, 1.0) == pytest.approx(1e-3, rel=1e-3)    # shallow: kh
    motion = waves.regular_paddle(0.05, 1.5, 0.3)
    k = waves.linear_wavenumber(1.5, 0.3)
    t = np.linspace(3.0, 10.0, 7001)
    amplitude = np.abs([motion.displacement(x) for x in t]).max()
    assert 2 * amplitude == pytest.approx(0.05 / waves.biesel_piston_ratio(k, 0.3), rel=1e-3)
    # the velocity is the derivative of the displacement, through the ramp too
    for x in (0.3, 2.0, 5.0):
        fd = (motion.displacement(x + 1e-6) - motion.displacement(x - 1e-6)) / 2e-6
        assert motion.velocity(x) == pytest.approx(fd, rel=1e-6)


def _goring_second_harmonic_stroke(height_m, period_s, depth_m):
    """The sin(2 omega t) displacement amplitude of a paddle driven by Goring's law (G1),
    u = c eta / (h + eta) with c = omega / k, under the second-order Stokes wave
    eta = H/2 cos(omega t) + eta_2 cos(2 omega t) at its face (eq. S2): the 2 omega
    cosine component of u over 2 omega, by quadrature over one period."""
    k = waves.linear_wavenumber(period_s, depth_m)
    omega = 2 * math.pi / period_s
    b = waves.stokes_bound_second_m(height_m, k, depth_m)

    def u(t):
        eta = 0.5 * height_m * math.cos(omega * t) + b * math.cos(2 * omega * t)
        return omega / k * eta / (depth_m + eta)
    u2 = 2 / period_s * quad(lambda t: u(t) * math.cos(2 * omega * t), 0, period_s, limit=200)[0]
    return u2 / (2 * omega)


def test_madsen_second_order_paddle_tends_to_the_long_wave_law():
    """eq. (M1) against an independent long-wave derivation: as kh -> 0 Madsen's second
    harmonic of the paddle is that of Goring's law (G1) under the second-order Stokes wave
    (S2), sign and phase included; the two part at O(kh^2) (dispersion, which Goring's law
    leaves out). In deep water the correction is negligible beside the first order."""
    h, H = 0.5, 0.005
    gaps = []
    for kh in (0.2, 0.1, 0.05):
        omega = math.sqrt(9.81 * kh / h * math.tanh(kh))
        k = kh / h
        madsen = waves.madsen_second_stroke_m(H, k, h)
        goring = _goring_second_harmonic_stroke(H, 2 * math.pi / omega, h)
        assert madsen > 0 and goring > 0
        gaps.append(abs(madsen / goring - 1))
    assert gaps[-1] < 0.01 and gaps[0] / gaps[-1] > 10          # second order in kh
    assert abs(waves.madsen_second_stroke_m(0.05, 40.0, 1.0)) < 0.01 * 0.05 / 4   # deep: under 1 % of S/2


def _schaffer_piston_second_stroke(height_m, period_s, depth_m, n_modes, g=9.81):
    """Schaffer's (1996) closed form of the superharmonic transfer function, his eq. (41)
    with (20), (21), (25d) and (33), at one frequency for a piston (hinge depth l -> inf,
    so M1 = M2 = 0): F+ = K^2 h / (c_0^2 (2 omega)^3) [-(g / omega) sum_j c_j k_j^2 /
    (k_j^2 - K^2) (omega^2 - 4 omega^2) + sum_jl c_j c_l (k_j + k_l) / ((k_j + k_l)^2 - K^2)
    H_jl], c_j = (omega^2 h / g) / D_j, D_j = (k_j h / 2) (k_j h / (sinh k_j h cosh k_j h) + 1),
    H_jl = 2 omega (omega^2 - g^2 k_j k_l / omega^2) + omega^3 - g^2 (k_j^2 + k_l^2) / (2 omega);
    its paddle amplitude is i F+ (H/2)^2 / (2 h) in the convention of eq. (W4). Returned
    as (a, b) of a sin(2 omega t) + b cos(2 omega t)."""
    h, omega = depth_m, 2 * math.pi / period_s
    k = np.concatenate([[waves.linear_wavenumber(period_s, h)],
                        1j * waves.evanescent_wavenumbers_1_m(omega, h, n_modes)]).astype(complex)
    big_k = waves.linear_wavenumber(period_s / 2, h)
    c = (omega ** 2 * h / g) / ((k * h / 2) * (k * h / (np.sinh(k * h) * np.cosh(k * h)) + 1))
    kj, kl = np.meshgrid(k, k, indexing="ij")
    h_jl = 2 * omega * (omega ** 2 - g ** 2 * kj * kl / omega ** 2) + omega ** 3 - g ** 2 * (kj ** 2 + kl ** 2) / (2 * omega)
    paddle = -(g / omega) * np.sum(c * k ** 2 / (k ** 2 - big_k ** 2) * (omega ** 2 - 4 * omega ** 2))
    forced = np.sum(np.outer(c, c) * (kj + kl) / ((kj + kl) ** 2 - big_k ** 2) * h_jl)
    f_plus = big_k ** 2 * h / (c[0] ** 2 * (2 * omega) ** 3) * (paddle + forced)
    xi_2 = 1j * f_plus * (height_m / 2) ** 2 / (2 * h)
    return xi_2.imag, xi_2.real


@pytest.mark.parametrize("period_s", [3.0, 1.4, 1.2, 1.0, 0.5])
def test_full_second_order_paddle_is_schaffers(period_s):
    """eqs. (W1)-(W4), derived here from the second-order boundary-value problem, against
    Schaffer's (1996) closed form (a different route: his Green's-theorem solution) at
    kh = 0.30-3.2, with the evanescent modes: the same to round-off. Without them (one
    mode) the two also agree with each other and not with Madsen's (M1) at kh = 0.82."""
    h, H = 0.2, 0.03
    for n in (0, 40):
        ours = waves.full_second_stroke_m(H, period_s, h, n_modes=n)
        np.testing.assert_allclose(ours, _schaffer_piston_second_stroke(H, period_s, h, n), rtol=1e-9, atol=1e-15)
    k = waves.linear_wavenumber(1.2, h)
    assert waves.full_second_stroke_m(H, 1.2, h, n_modes=0)[0] / waves.madsen_second_stroke_m(H, k, h) > 1.2


def test_full_second_order_paddle_limits_and_modes():
    """The evanescent wavenumbers solve kappa tan(kappa h) = -omega^2 / g in their own
    intervals; 200 modes are converged to 0.1 % (against 1,600); as kh -> 0 the full
    theory tends to Madsen's long-wave (M1), at kh = 0.69 it asks for 23 % more motion
    (the share of the first-order free harmonic that (M1) leaves)."""
    h, H = 0.2, 0.03
    omega = 2 * math.pi / 1.4
    kappa = waves.evanescent_wavenumbers_1_m(omega, h, 50)
    np.testing.assert_allclose(kappa * np.tan(kappa * h), -omega ** 2 / 9.81, rtol=1e-10)
    assert np.all((kappa * h > (np.arange(1, 51) - 0.5) * math.pi) & (kappa * h < np.arange(1, 51) * math.pi))
    a200 = waves.full_second_stroke_m(H, 1.4, h)[0]
    assert a200 == pytest.approx(waves.full_second_stroke_m(H, 1.4, h, n_modes=1600)[0], rel=1e-3)
    k = waves.linear_wavenumber(1.4, h)
    assert a200 / waves.madsen_second_stroke_m(H, k, h) == pytest.approx(1.23, abs=0.01)
    gaps = []
    for kh in (0.2, 0.1, 0.05):
        T = 2 * math.pi / math.sqrt(9.81 * kh / 0.5 * math.tanh(kh))
        full, out_of_phase = waves.full_second_stroke_m(0.005, T, 0.5)
        gaps.append(abs(full / waves.madsen_second_stroke_m(0.005, kh / 0.5, 0.5) - 1))
        assert abs(out_of_phase) < 1e-3 * full
    assert gaps[-1] < 1e-4 and gaps[0] > 10 * gaps[-1]


def test_second_order_regular_motion_and_its_face_elevation():
    """order = 2: after the ramp the paddle's displacement has Biesel's first harmonic and
    the full theory's second, in and out of phase (Fourier components over whole
    periods), or Madsen's with second_order_theory = "long_wave"; its velocity is its
    derivative through the ramp, and the elevation an absorbing paddle expects at its face
    carries the bound harmonic (S2). The second-order range (Ursell number) gets a warning."""
    h, T, H = 0.2, 1.0, 0.045
    k = waves.linear_wavenumber(T, h)
    omega = 2 * math.pi / T
    t = np.linspace(3 * T, 7 * T, 8001)
    a, b = waves.full_second_stroke_m(H, T, h)
    for theory, (sin2, cos2) in (("full", (a, b)), ("long_wave", (waves.madsen_second_stroke_m(H, k, h), 0.0))):
        motion = waves.regular_paddle(H, T, h, ramp_periods=2, order=2, second_order_theory=theory)
        xi = np.array([motion.displacement(x) for x in t])
        z1 = 2 * np.trapezoid(xi * np.sin(omega * t), t) / (4 * T)
        assert z1 == pytest.approx(0.5 * H / waves.biesel_piston_ratio(k, h), rel=1e-6)
        assert 2 * np.trapezoid(xi * np.sin(2 * omega * t), t) / (4 * T) == pytest.approx(sin2, rel=1e-6)
        assert 2 * np.trapezoid(xi * np.cos(2 * omega * t), t) / (4 * T) == pytest.approx(cos2, abs=1e-6 * abs(sin2))
        for x in (0.3, 1.1, 5.0):
            fd = (motion.displacement(x + 1e-6) - motion.displacement(x - 1e-6)) / 2e-6
            assert motion.velocity(x) == pytest.approx(fd, rel=1e-6)
    assert abs(b) > 0.05 * a                      # kh = 1.04: the out-of-phase part counts
    eta0 = motion.face_elevation(h)
    bound = waves.stokes_bound_second_m(H, k, h)
    np.testing.assert_allclose([eta0(x) for x in t[::100]],
                               0.5 * H * np.cos(omega * t[::100]) + bound * np.cos(2 * omega * t[::100]), atol=1e-9)
    assert motion.warning is None and "second order" in motion.description
    assert waves.regular_paddle(H, T, h).second_m == 0.0
    long_wave = waves.regular_paddle(0.03, 4.0, 0.2, order=2)          # H L^2 / h^3 = 64
    assert "Ursell" in long_wave.warning


def test_breaking_warnings():
    assert waves.breaking_warning(0.16, 0.2, None)            # H/h = 0.8
    assert waves.breaking_warning(0.06, 0.2, None) is None
    assert waves.breaking_warning(0.1, 1.0, 0.5)               # H/L = 0.2
    assert waves.solitary_paddle(0.06, 0.2).warning is None


def _crest(t, period):
    """A smooth single crest of height 1 lasting one period (a sin^2 pulse)."""
    return np.where((t >= 0) & (t <= period), np.sin(np.pi * np.clip(t, 0, period) / period) ** 2, 0.0)


@pytest.mark.parametrize("period_s, depth_m", [(1.0, 0.5), (2.0, 0.5), (4.0, 0.2)])
def test_linear_paddle_rebuilds_its_target_elevation(period_s, depth_m):
    """eq. (L1): the paddle motion of a single crest, read back through linear theory
    (the inverse transfer), gives the target elevation to 1e-3 of its height, on the
    paddle's clock (the target delayed by one period, the lead linear theory needs)."""
    t, xi = waves.linear_paddle(lambda tt: float(_crest(tt, period_s)), period_s, period_s, depth_m)
    dt = t[1] - t[0]
    u = np.gradient(xi, dt)
    eta = waves.linear_paddle_elevation(u, dt, depth_m)
    target = _crest(t - period_s, period_s)
    assert np.abs(eta - target).max() < 1e-3


def test_linear_paddle_gain_is_biesel_and_tends_to_the_long_wave_law():
    """G(omega) = omega / F(kh) (Biesel's H/S at every frequency) and G(0) = sqrt(g/h); a
    long, low crest (kh = 0.05) gets the linearised Goring stroke sqrt(g/h) * integral of
    eta dt within 0.5 %."""
    h, T = 0.5, 2.0
    k = waves.linear_wavenumber(T, h)
    omega = 2 * math.pi / T
    assert waves.piston_velocity_gain(omega, h)[0] == pytest.approx(omega / waves.biesel_piston_ratio(k, h), rel=1e-12)
    assert waves.piston_velocity_gain(0.0, h)[0] == pytest.approx(math.sqrt(9.81 / h))
    assert waves.piston_velocity_gain(1e-4, h)[0] == pytest.approx(math.sqrt(9.81 / h), rel=1e-6)
    long_T = 2 * math.pi / (0.05 / h * math.sqrt(9.81 * h))     # kh = 0.05
    t, xi = waves.linear_paddle(lambda tt: 0.01 * float(_crest(tt, long_T)), long_T, long_T, h)
    assert xi[-1] == pytest.approx(math.sqrt(9.81 / h) * 0.01 * long_T / 2, rel=5e-3)


def test_paddle_theory_choice():
    """theory = "auto": Goring's long-wave law in shallow water, linear theory at kh = 2.08
    (the seed's spilling wave, T = 1 s in 0.5 m: kh = 2.08). The linear paddle's net stroke is the
    zero-frequency gain times the crest's integral, sqrt(g / h) H T / 2 (the crest's mass
    leaves as a long wave), larger than Goring's c H T / (2 h) at the crest's slower speed."""
    assert "long-wave" in waves.cnoidal_paddle(0.04, 2.0, 0.2).description
    deep = waves.cnoidal_paddle(0.1, 1.0, 0.5)
    assert "linear paddle theory at kh = 2.08" in deep.description
    assert deep.stroke_m == pytest.approx(math.sqrt(9.81 / 0.5) * 0.1 * 1.0 / 2, rel=2e-3)
    assert "long-wave" in waves.solitary_paddle(0.06, 0.2).description
    assert "linear" in waves.solitary_paddle(0.06, 0.2, theory="linear").description


def test_two_gauge_separation_recovers_incident_and_reflected_amplitudes():
    """Goda & Suzuki (1976): a synthetic partial standing wave, incident 2 cm and reflected
    0.6 cm with an arbitrary phase, sampled at two gauges a fifth of a wavelength apart
    over ten periods and a bit: both amplitudes come back to 1e-3 of the incident one."""
    T, h = 1.2, 0.3
    k = waves.linear_wavenumber(T, h)
    omega = 2 * math.pi / T
    t = np.arange(0.0, 10.3 * T, T / 200)
    dl = 0.2 * 2 * math.pi / k
    def eta(x):
        return 0.02 * np.cos(omega * t - k * x + 0.4) + 0.006 * np.cos(omega * t + k * x + 1.9)
    a_i, a_r = waves.incident_reflected(t, eta(1.0), eta(1.0 + dl), T, dl, h)
    assert a_i == pytest.approx(0.02, abs=2e-5) and a_r == pytest.approx(0.006, abs=2e-5)


@pytest.mark.parametrize("decay_1_m", [0.0, 0.45])
def test_paddle_reflection_of_a_regular_wave_from_a_synthetic_record(tmp_path, decay_1_m):
    """validation.regular_reflection on a record made by hand: the paddle's wave G (2 cm)
    alone until the wall's reflection R (1.5 cm) is back at the gauges, then R and, once
    it has been to the paddle and back, G plus 0.3 R at an arbitrary phase going to the
    wall; from 8 s on the paddle backs off by 2 mm/s, and its own wave's phase at the
    gauge with it. K_p comes back as 0.3 (the drift taken out; without that correction
    the same record reads 0.27), with no scatter; a standing wave by the wall whose
    height grows by 1 % a second has the envelope's mean, trend and spread of that
    growth over the last 20 periods. With both waves decaying at 0.45 /m along their
    way (the scheme's damping at this kh) the undamped split reads K_p 0.312 (a leak of
    about alpha dl / 2 = 0.07 of R into I, whose share of K_p depends on the phases);
    the decay is read from the clean span to 1e-3, and the split with it gives 0.3."""
    import json
    from mpsfloe.validation import regular_reflection
    T, h, xp, x_wall = 1.0, 0.2, 0.3, 3.5
    k, omega = waves.linear_wavenumber(T, h), 2 * math.pi / T
    cg = waves.group_velocity_m_s(T, h)
    gauges = {"A": 1.0, "B": 1.3031, "W": 3.45}
    t = np.arange(0.0, 30.0 + 1e-9, 0.01)
    back = (2 * x_wall - xp - gauges["A"]) / cg
    again = back + 2 * (gauges["A"] - xp) / cg
    G, R = 0.02 * np.exp(0.7j), 0.015 * np.exp(-1.1j)
    drift = np.where(t < 8.0, 0.0, -0.002 * (t - 8.0))   # the paddle backs off from 8 s on
    lag = (gauges["A"] - xp) / cg
    own = G * np.exp(1j * k * np.interp(t - lag, t, drift))   # its wave's phase at A follows it
    inc = np.where(t < again, own, own + 0.3 * R * np.exp(2.2j))
    ref = np.where(t < back, 0.0, R)
    rows = ["time_s,gauge,x_m,y_m,eta_m,surface_m,discharge_m2_s,pressure_Pa"]
    eta = {}
    for name, x in gauges.items():
        if name == "W":   # a standing wave by the wall whose height grows 1 % a second
            eta[name] = 0.03 * (1.0 + 0.01 * t) * np.cos(omega * t)
        else:
            dx = x - gauges["A"]
            kappa = k - 1j * decay_1_m
            eta[name] = np.real((inc * np.exp(-1j * kappa * dx) + ref * np.exp(1j * kappa * dx)) * np.exp(1j * omega * t))
    for i, ti in enumerate(t):
        rows += [f"{ti:.2f},{n},{x},,{eta[n][i]:.9f},,," for n, x in gauges.items()]
    (tmp_path / "gauges.csv").write_text("\n".join(rows) + "\n")
    (tmp_path / "paddle.csv").write_text("time_s,displacement_m\n" + "".join(
        f"{ti:.2f},{xi:.9f}\n" for ti, xi in zip(t, drift)))
    (tmp_path / "case.json").write_text(json.dumps({
        "wavemaker": {"period_s": T, "depth_m": h, "x_m": xp, "ramp_periods": 2.0},
        "domain": {"x_max_m": x_wall}, "fluid": {"gravity_m_s2": 9.81}}))
    res = regular_reflection(tmp_path)
    undamped = decay_1_m == 0      # the headline split leaves the decay out
    assert res["generated_m"] == pytest.approx(0.02, rel=1e-3 if undamped else 0.1)
    assert res["paddle_drift_m"] < -0.02
    assert res["paddle_reflection"] == pytest.approx(0.3, abs=2e-3 if undamped else 0.02)
    assert res["paddle_reflection_se"] == pytest.approx(0.0, abs=1e-3)
    assert res["decay_1_m"] == pytest.approx(decay_1_m, abs=1e-3)
    assert res["paddle_reflection_decay_split"] == pytest.approx(0.3, abs=2e-3)
    if decay_1_m > 0:
        assert abs(res["paddle_reflection"] - 0.3) > 0.01       # the undamped split: 0.312 at this phase
    # the last 20 periods, 10-30 s: heights 0.06 (1 + 0.01 t) at the periods' centres
    mid = 0.06 * (1.0 + 0.01 * 20.0)
    assert np.mean(res["envelope_m"]) == pytest.approx(mid, rel=1e-3)
    assert res["envelope_trend"] == pytest.approx(0.06 * 0.01 * 19 / mid, rel=1e-2)
    assert res["envelope_spread"] == pytest.approx(0.06 * 0.01 * 19 / mid, rel=1e-2)


def test_absorption_gain_and_the_face_elevation_of_each_motion():
    """eq. (A1): G = omega / F(kh) at a wave's period, sqrt(g/h) without one. The elevation
    an absorbing paddle expects at its face: H/2 cos(omega t) for regular waves once the
    ramp is over (Biesel's H for the paddle's stroke), the target crest for the linear
    solitary paddle (linear theory read back to 1e-3 of H) and for Goring's paddle (its
    inverse, h u / (c - u), to 1e-3 of H); zero for a still paddle."""
    h, T, H = 0.3, 1.2, 0.03
    omega = 2 * math.pi / T
    k = waves.linear_wavenumber(T, h)
    assert waves.absorption_gain_1_s(h) == pytest.approx(math.sqrt(9.81 / h))
    assert waves.absorption_gain_1_s(h, T) == pytest.approx(omega / waves.biesel_piston_ratio(k, h), rel=1e-12)
    assert waves.absorption_velocity_m_s(0.012, 0.010, 3.0) == pytest.approx(-0.006)
    eta0 = waves.regular_paddle(H, T, h, ramp_periods=2).face_elevation(h)
    t = np.linspace(2 * T, 6 * T, 97)
    np.testing.assert_allclose([eta0(tt) for tt in t], 0.5 * H * np.cos(omega * t), atol=1e-9)
    for theory in ("linear", "long_wave"):
        motion = waves.solitary_paddle(0.02, 0.2, theory=theory)
        eta0 = motion.face_elevation(0.2)
        t = np.linspace(motion.time_s[0], motion.time_s[-1], 4001)
        assert max(eta0(tt) for tt in t) == pytest.approx(0.02, abs=2e-5), theory
    still = waves.PaddleMotion(np.array([0.0, 1.0]), np.zeros(2), "still").face_elevation(0.2)
    assert still(0.5) == 0.0 and still(5.0) == 0.0


def _water_before_the_paddle(paddle, d):
    """A 10 x 20 block of fluid at full number density in front of the paddle's face
    (x = 0.1 m), beside the paddle's 2 wall and 2 dummy rows."""
    from mpsfloe.state import FLUID, Particles
    X, Y = np.meshgrid(0.1 + (np.arange(10) + 0.5) * d, (np.arange(20) + 0.5) * d)
    fluid = np.column_stack([X.ravel(), Y.ravel()])
    wall = paddle.particles(2, 2, 1000.0)
    s = Particles.from_arrays(np.vstack([fluid, wall.pos_m]), np.r_[np.full(len(fluid), FLUID), wall.kind],
                              np.full(len(fluid) + wall.count, 1000.0),
                              mover=np.r_[np.zeros(len(fluid), np.int8), wall.mover])
    s.number_density[:] = 6.0
    return s


def test_an_absorbing_paddle_moves_with_the_wave_that_reaches_it():
    """A still absorbing paddle (wave = "still") in front of a flat water column: the
    first step fixes the still surface; raised by 5 mm, the surface at its face moves it
    back at sqrt(g/h) * 5 mm/s (A1, the long-wave gain) once the low-pass has caught up,
    and its particles by that velocity times dt."""
    from mpsfloe.boundaries import Paddle
    from mpsfloe.config.schema import WavemakerCfg
    from mpsfloe.state import FLUID, PADDLE
    d, h = 0.01, 0.2
    cfg = WavemakerCfg(x_m=0.1, y_min_m=0.0, y_max_m=0.3, depth_m=h, wave="still", absorption=True,
                       absorption_filter_s=0.001, absorption_drift_s=0.0)
    paddle = Paddle(cfg, waves.PaddleMotion(np.array([0.0, 1.0]), np.zeros(2), "still"), d, n0=6.0, g_m_s2=9.81)
    s = _water_before_the_paddle(paddle, d)
    dt = 1e-3
    paddle.before_step(s, 0.0, dt)
    assert paddle.absorption_m_s == 0.0 and paddle.displacement_m == 0.0
    s.pos_m[s.kind == FLUID, 1] += 0.005
    x_before = s.pos_m[s.kind == PADDLE, 0].copy()
    for n in range(1, 40):
        paddle.before_step(s, n * dt, dt)
    expected = -math.sqrt(9.81 / h) * 0.005
    assert paddle.absorption_m_s == pytest.approx(expected, rel=1e-6)
    assert paddle.velocity_m_s == pytest.approx(expected, rel=1e-6)
    assert paddle.displacement_m == pytest.approx(paddle.absorbed_m) and paddle.absorbed_m < 0
    assert (s.pos_m[s.kind == PADDLE, 0] - x_before) == pytest.approx(paddle.displacement_m)


def test_the_drift_correction_holds_the_mean_position_and_passes_the_wave():
    """Eq. (A2): with no drift correction the absorption's displacement is the plain
    integral of u_a; with time constant tau a steady u_a moves the paddle by
    u_a tau (1 - exp(-t / tau)) (exact, whatever the step), and a correction at period
    T comes through with the gain omega tau / sqrt(1 + (omega tau)^2) of a first-order
    high-pass (to 1e-3 of the wave's; at tau = 10 T, the default, that gain is
    1 - 1.3e-4) while a steady offset can move the paddle by u_a tau at most."""
    assert waves.drift_corrected_absorption(0.02, 0.1, 1e-3, 0.0) == pytest.approx((0.02, 0.1 + 2e-5))
    tau, u_a = 5.0, -0.01
    for dt in (1e-3, 0.05):
        x = 0.0
        for _ in range(int(round(20.0 / dt))):
            _, x = waves.drift_corrected_absorption(u_a, x, dt, tau)
        assert x == pytest.approx(u_a * tau * (1 - math.exp(-20.0 / tau)), rel=1e-9)
    T, dt = 1.0, 1e-3
    omega = 2 * math.pi / T
    for tau in (0.5, 2.0, 10.0):
        t = np.arange(int(round(60 * tau / dt))) * dt
        x, v = 0.0, np.empty(len(t))
        for n, tt in enumerate(t):
            v[n], x = waves.drift_corrected_absorption(math.cos(omega * tt), x, dt, tau)
        late = t > t[-1] - 10 * T
        gain = abs(waves.complex_amplitude(t[late], v[late], omega)) / abs(
            waves.complex_amplitude(t[late], np.cos(omega * t[late]), omega))
        wt = omega * tau
        assert gain == pytest.approx(wt / math.sqrt(1 + wt * wt), abs=1e-3), tau


def test_an_absorbing_paddle_under_a_steady_offset_stays_near_its_programme():
    """A still absorbing paddle with a drift correction of 10 s under a surface held 2 mm
    above the still level: without the correction (the default for a wave that is not
    regular, whose water must leave through the paddle) it
    would walk back by sqrt(g/h) 2 mm = 1.4 cm/s for ever (1.4 m in 100 s); with it, it
    settles at u_a tau = 14 cm and stops moving."""
    from mpsfloe.boundaries import DRIFT_PERIODS, Paddle
    from mpsfloe.config.schema import WavemakerCfg
    from mpsfloe.state import FLUID
    d, h = 0.01, 0.2
    still = waves.PaddleMotion(np.array([0.0, 1.0]), np.zeros(2), "still")
    cfg = WavemakerCfg(x_m=0.1, y_min_m=0.0, y_max_m=0.3, depth_m=h, wave="still", absorption=True)
    assert Paddle(cfg, still, d, n0=6.0, g_m_s2=9.81).drift_s == 0.0
    regular = WavemakerCfg(x_m=0.1, y_min_m=0.0, y_max_m=0.3, depth_m=h, wave="regular", height_m=0.02,
                           period_s=1.2, absorption=True)
    assert Paddle(regular, waves.regular_paddle(0.02, 1.2, h), d, n0=6.0, g_m_s2=9.81).drift_s == \
        pytest.approx(DRIFT_PERIODS * 1.2)
    cfg = cfg.model_copy(update={"absorption_drift_s": 10.0})
    paddle = Paddle(cfg, still, d, n0=6.0, g_m_s2=9.81)
    s = _water_before_the_paddle(paddle, d)
    dt = 0.02
    paddle.before_step(s, 0.0, dt)
    s.pos_m[s.kind == FLUID, 1] += 0.002
    for n in range(1, 5000):
        s.pos_m[s.kind == FLUID, 0] += paddle.displacement_m - s.pos_m[s.kind == FLUID, 0].min() + 0.1 + 0.5 * d
        paddle.before_step(s, n * dt, dt)
    u_a = -math.sqrt(9.81 / h) * 0.002
    # the steady offset from the second step on: u_a tau (1 - exp(-t / tau)), eq. (A2)
    assert paddle.displacement_m == pytest.approx(u_a * 10.0 * (1 - math.exp(-4998 * dt / 10.0)), rel=1e-3)
    assert abs(paddle.velocity_m_s) < 1e-3 * abs(u_a)


def test_flume_harmonics_of_a_synthetic_record(tmp_path):
    """validation.flume_harmonics on a record made by hand: an incident wave of 0.6 H
    with a second harmonic of 0.1 H, and a reflected one of 0.12 of the incident, at the
    flume's four gauges (B a quarter wavelength beyond A): the first and second harmonics
    at each gauge, the incident height and the reflection coefficient come back to 1e-3.
    The window opens when the end of the paddle's two-period ramp reaches D (2.2 m from
    the paddle) at the group velocity, 0.93 m/s: at 4.37 s, 4.4 s rounded up to the
    gauges' sampling; a record that ends before the
    window's five periods do is refused."""
    import csv
    import json
    from mpsfloe.validation import FLUME_GAUGES, flume_harmonics
    H, T, h = 0.045, 1.0, 0.2
    k = waves.linear_wavenumber(T, h)
    omega = 2 * math.pi / T
    x = dict(zip(FLUME_GAUGES, (1.0, 1.0 + 0.5 * math.pi / k, 2.0, 2.5)))
    (tmp_path / "case.json").write_text(json.dumps({"wavemaker": {"depth_m": h, "x_m": 0.3, "ramp_periods": 2.0},
                                                    "particles": {"spacing_m": 0.01}, "mps": {"scheme": "standard"}}))
    t = np.arange(0.0, 9.5, 0.01)
    with open(tmp_path / "gauges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "gauge", "x_m", "eta_m"])
        for tt in t:
            for name, xx in x.items():
                eta = (0.3 * H * math.cos(omega * tt - k * xx) + 0.036 * H * math.cos(omega * tt + k * xx + 0.7)
                       + 0.05 * H * math.cos(2 * omega * tt - 0.3))
                w.writerow([f"{tt:.2f}", name, xx, eta])
    r = flume_harmonics(tmp_path, H, T)
    assert 0 <= r["window_s"][0] - (2.0 + 2.2 / waves.group_velocity_m_s(T, h)) < 0.1
    assert r["window_s"][0] == pytest.approx(4.4, abs=1e-9)
    assert r["incident"] == pytest.approx(0.6, abs=1e-3) and r["reflection"] == pytest.approx(0.12, abs=1e-3)
    for g in r["gauges"].values():
        assert g["second"] == pytest.approx(0.1, abs=1e-3) and g["third"] == pytest.approx(0.0, abs=1e-3)
        assert 0.6 * 0.88 - 1e-3 <= g["first"] <= 0.6 * 1.12 + 1e-3   # incident +- reflected
        assert g["height"] >= g["first"] - 1e-3
    assert r["stokes_first"] == pytest.approx(0.977, abs=1e-3)
    with pytest.raises(ValueError, match="before the window"):
        flume_harmonics(tmp_path, H, T, periods=6)


def test_stokes_third_order_harmonics():
    """Eq. (S3): the second harmonic is S2's (stokes_bound_second_m), the third is
    Skjelbreia's (1959) k^2 a^3 B33 with B33 = 3 (8 cosh^6 kh + 1) / (64 sinh^6 kh) to
    leading order, 3/8 k^2 a^3 in deep water, and the profile's crest-to-trough height
    is H; at kh = 1.04 and a third of Miche's limit the first harmonic is 2.3 % below H/2."""
    h = 0.2
    for T, H in ((1.4, 0.052), (1.0, 0.045), (0.6, 0.025)):
        k = waves.linear_wavenumber(T, h)
        a1, a2, a3 = waves.stokes_harmonics_m(H, k, h)
        kh, eps = k * h, k * H / 2
        assert a2 == pytest.approx(waves.stokes_bound_second_m(H, k, h), rel=1e-12)
        b33 = 3.0 * (8.0 * math.cosh(kh) ** 6 + 1.0) / (64.0 * math.sinh(kh) ** 6)
        assert a3 == pytest.approx(eps ** 3 * b33 / k, rel=1e-12)
        theta = np.linspace(0.0, 2.0 * math.pi, 3601)
        eta = a1 * np.cos(theta) + a2 * np.cos(2 * theta) + a3 * np.cos(3 * theta)
        assert eta.max() - eta.min() == pytest.approx(H, rel=1e-9)
    a1, _, a3 = waves.stokes_harmonics_m(0.01, 10.0, 10.0)             # deep water, epsilon = 0.05
    assert a1 == pytest.approx(0.005 * (1 - 3 / 8 * 0.05 ** 2), rel=1e-12)
    assert a3 == pytest.approx(0.005 * 3 / 8 * 0.05 ** 2, rel=1e-9)
    k = waves.linear_wavenumber(1.0, h)
    assert 2 * waves.stokes_harmonics_m(0.045, k, h)[0] / 0.045 == pytest.approx(0.977, abs=1e-3)


def test_periodic_wave_height_of_a_noisy_stokes_record():
    """waves.periodic_wave_height_m of a third-order Stokes record over five periods with
    particle-like noise (1 mm rms, uncorrelated from sample to sample) gives its height H
    to 1 %, where the first harmonic alone gives 2.3 % less and the record's max - min
    several per cent more."""
    H, T, h = 0.045, 1.0, 0.2
    k = waves.linear_wavenumber(T, h)
    a1, a2, a3 = waves.stokes_harmonics_m(H, k, h)
    t = np.arange(4.4, 9.4 + 1e-9, 0.01)
    th = 2 * math.pi * t / T
    eta = a1 * np.cos(th) + a2 * np.cos(2 * th) + a3 * np.cos(3 * th)
    noisy = eta + np.random.default_rng(5).normal(0.0, 0.001, len(t))
    assert waves.periodic_wave_height_m(t, eta, T) == pytest.approx(H, rel=1e-4)
    assert waves.periodic_wave_height_m(t, noisy, T) == pytest.approx(H, rel=0.01)
    assert noisy.max() - noisy.min() > 1.04 * H
    assert 2 * abs(waves.complex_amplitude(t, noisy, 2 * math.pi / T)) < 0.985 * H


def test_gauge_heights_reported_after_a_regular_wave_run(tmp_path):
    """wave_target.report_gauge_heights: each gauge's height over the last three periods
    (eq. T3) against the asked H, in summary.json; a gauge the ramp's end has not reached
    by the window (at the group velocity) is marked not established; none for a solitary
    wave."""
    import csv
    import json
    from mpsfloe import wave_target as wt
    H, T, h = 0.045, 1.0, 0.2
    wm = {"wave": "regular", "height_m": H, "period_s": T, "depth_m": h, "x_m": 0.3, "ramp_periods": 2.0,
          "start_time_s": 0.0, "paddle_height_m": None}
    (tmp_path / "case.json").write_text(json.dumps({"wavemaker": wm, "fluid": {"gravity_m_s2": 9.81}}))
    (tmp_path / "summary.json").write_text(json.dumps({"steps": 1}))
    k = waves.linear_wavenumber(T, h)
    a1, a2, a3 = waves.stokes_harmonics_m(0.9 * H, k, h)
    cg = waves.group_velocity_m_s(T, h)
    near, far = 1.0, 0.3 + (6.0 - 3 * T - 2 * T) * cg + 0.5      # far: the ramp's end arrives after 3 s
    with open(tmp_path / "gauges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "gauge", "x_m", "eta_m"])
        for t in np.arange(0.0, 6.0 + 1e-9, 0.01):
            for name, x in (("A", near), ("F", far)):
                th = 2 * math.pi * t / T - k * x
                w.writerow([f"{t:.2f}", name, x, a1 * math.cos(th) + a2 * math.cos(2 * th) + a3 * math.cos(3 * th)])
    r = wt.report_gauge_heights(tmp_path)
    assert r["window_s"] == pytest.approx([3.0, 6.0])
    assert r["gauges"]["A"]["ratio"] == pytest.approx(0.9, abs=2e-3) and r["gauges"]["A"]["established"]
    assert not r["gauges"]["F"]["established"]
    assert json.loads((tmp_path / "summary.json").read_text())["wave_heights"]["gauges"]["A"]["height_m"] == \
        pytest.approx(0.9 * H, abs=1e-4)
    (tmp_path / "case.json").write_text(json.dumps({"wavemaker": {**wm, "wave": "solitary"}, "fluid": {}}))
    assert wt.report_gauge_heights(tmp_path) is None


def test_cnoidal_train_paddle_follows_goring_law():
    """eq. (G2): after the ramp the paddle's path is periodic, its velocity is Goring's
    c eta / (h + eta) of the cnoidal wave at its own face (the inverse, h u / (c - u), gives
    the wave's elevation there to 1e-6 m), and a long, low train's stroke tends to the
    long-wave paddle's H / (k h), k = 2 pi / (c T); a period too short for cnoidal theory is
    refused, and so is order 2 with it; linear theory warns where the wave is cnoidal."""
    from mpsfloe.config import load_case
    from mpsfloe.config.checks import CaseError
    H, T, h = 0.055, 1.866, 0.2
    m = waves.cnoidal_train_paddle(H, T, h)
    wave, face = m.wave, m.face_elevation(h)
    for t in np.linspace(2 * T + 0.05, 4 * T, 23):
        assert m.displacement(t + T) == pytest.approx(m.displacement(t), abs=1e-9)
        xi = m.displacement(t)
        assert face(t) == pytest.approx(float(wave.elevation(xi / wave.wavelength_m - t / T)), abs=1e-6)
    ts = np.linspace(0.0, 3 * T, 3001)
    assert np.allclose(np.gradient([m.displacement(t) for t in ts], ts), [m.velocity(t) for t in ts], atol=2e-4)
    low = waves.cnoidal_train_paddle(0.002, 6.0, h)
    assert low.stroke_m == pytest.approx(0.002 * low.wave.celerity_m_s * 6.0 / (2 * math.pi * h), rel=0.02)
    with pytest.raises(ValueError, match="cnoidal"):
        waves.cnoidal_train_paddle(0.03, 0.6, h)
    assert "cnoidal train" in waves.regular_paddle(H, T, h).warning          # Ursell number 43
    assert waves.regular_paddle(0.045, 1.0, h).warning is None               # the flume's, 8.3
    with pytest.raises(CaseError, match="cnoidal train"):
        load_case("wave_flume", ['wavemaker.theory="long_wave"', "wavemaker.order=2"])


def test_section_energy_flux_of_a_linear_wave():
    """validation.section_energy_flux_W_m over one period of a linear wave (a = 1 cm, T = 1 s,
    h = 0.2 m) laid on a 2 mm lattice, its pressure and velocity those of linear theory:
    the mean is rho g a^2 c_g / 2 to 1 % (measured +0.5 %); a wave going the other way gives minus that."""
    from mpsfloe.validation import section_energy_flux_W_m
    a, T, h, d, rho, g = 0.01, 1.0, 0.2, 0.002, 1000.0, 9.81
    k, omega = waves.linear_wavenumber(T, h), 2 * math.pi / T
    X, Y = np.meshgrid(np.arange(0.4, 0.6, d) + d / 2, np.arange(0.0, h + 2 * a, d) + d / 2)
    x, y = X.ravel(), Y.ravel()
    for sign in (1.0, -1.0):
        flux = []
        for t in np.arange(0.0, T, T / 40):
            phase = k * x - sign * omega * t
            keep = y < h + a * np.cos(phase)
            p = rho * g * (h - y) + rho * g * a * np.cos(phase) * np.cosh(k * y) / math.cosh(k * h)
            u = sign * a * omega * np.cosh(k * y) / math.sinh(k * h) * np.cos(phase)
            v = a * omega * np.sinh(k * y) / math.sinh(k * h) * np.sin(phase)
            flux.append(section_energy_flux_W_m(np.column_stack([x, y])[keep], np.column_stack([u, v])[keep],
                                                p[keep], 0.5, d, h, rho, g))
        assert np.mean(flux) == pytest.approx(sign * 0.5 * rho * g * a * a * waves.group_velocity_m_s(T, h), rel=0.01)


def test_sloshing_decay_of_a_synthetic_record(tmp_path):
    """validation.sloshing_decay on gauge records made by hand: the first standing mode
    a0 exp(-sigma t) cos(omega t) of a 0.6 m box, 0.2 m deep, with a second mode and a
    drift of the mean level beside it (both even: the left-minus-right amplitude cancels
    them), seen 3 cm from each wall: a0, sigma and omega come back to 1e-4, and linear
    theory's omega and the box's depth are found from the case."""
    import csv
    import json
    from mpsfloe.validation import sloshing_decay
    L, h, a0, sigma, omega = 0.6, 0.2, 0.02, 0.3, 6.4
    k = math.pi / L
    case = {"particles": {"spacing_m": 0.01}, "mps": {"scheme": "standard"}, "fluid": {"gravity_m_s2": 9.81},
            "solids": [{"type": "tank", "x_min_m": 0.0, "x_max_m": L}],
            "fluid_regions": [{"vertices_m": [[0, 0], [L, 0], [L, h], [0, h]]}]}
    (tmp_path / "case.json").write_text(json.dumps(case))
    t = np.arange(0.0, 8.0, 0.005)
    with open(tmp_path / "gauges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "gauge", "x_m", "surface_m"])
        for tt in t:
            for name, xx in (("left", 0.03), ("middle", 0.3), ("right", 0.57)):
                y = (h + 0.001 * tt + a0 * math.exp(-sigma * tt) * math.cos(omega * tt) * math.cos(k * xx)
                     + 0.004 * math.cos(9.0 * tt) * math.cos(2 * k * xx))
                w.writerow([f"{tt:.3f}", name, xx, y])
    r = sloshing_decay(tmp_path)
    assert r["depth_m"] == pytest.approx(h) and r["kh"] == pytest.approx(k * h)
    assert r["omega_linear_rad_s"] == pytest.approx(math.sqrt(9.81 * k * math.tanh(k * h)))
    assert r["fit_amplitude_m"] == pytest.approx(a0, abs=1e-4)
    assert r["sigma_1_s"] == pytest.approx(sigma, abs=1e-4) and r["omega_rad_s"] == pytest.approx(omega, abs=1e-4)
    assert r["period_amplitudes_m"][0] < a0 and r["period_amplitudes_m"][-1] < 0.2 * a0


# ----------------------------------------------------------------- the wave target

def test_shoaling_coefficient_limits_and_its_textbook_minimum():
    """eq. (T1) from deep water: K_s = sqrt(c_g0 / c_g) falls to its minimum 0.913 near
    h / L0 = 0.15 before it rises (Dean & Dalrymple 1991, fig. 4.7); long waves follow
    Green's law (T2); equal depths give 1."""
    from mpsfloe import wave_target as wt
    T = 2.0
    L0 = 9.81 * T ** 2 / (2 * math.pi)
    ratios = np.linspace(0.05, 0.4, 351)
    ks = np.array([wt.shoaling_coefficient(L0, r * L0, T) for r in ratios])
    assert ks.min() == pytest.approx(0.913, abs=0.002)
    assert ratios[ks.argmin()] == pytest.approx(0.15, abs=0.02)
    assert wt.shoaling_coefficient(0.2, 0.1, 200.0) == pytest.approx(2 ** 0.25, rel=1e-3)
    assert wt.shoaling_coefficient(0.2, 0.1, None) == pytest.approx(2 ** 0.25)
    assert wt.shoaling_coefficient(0.3, 0.3, 1.0) == pytest.approx(1.0)


def test_height_at_a_gauge_and_the_still_depth_of_a_lattice():
    """eq. (T3): the crest-to-trough height of a regular record over its last whole
    periods: a third-order Stokes wave's H (its first harmonic alone is 1.5 % less), the
    ramp before the last periods and a mean level beside it not counted; a single wave's
    largest elevation; the still depth is a lattice column's particle count times d."""
    from mpsfloe import wave_target as wt
    T, H = 0.8, 0.04
    a1, a2, a3 = waves.stokes_harmonics_m(H, waves.linear_wavenumber(T, 0.2), 0.2)
    t = np.arange(0.0, 6.0, 0.01)
    ramp = np.clip(t / 2.0, 0, 1)
    th = 2 * math.pi * t / T + 0.3
    eta = ramp * (a1 * np.cos(th) + a2 * np.cos(2 * th) + a3 * np.cos(3 * th)) + 0.002
    assert 2 * a1 < 0.99 * H
    assert wt.height_at(t, eta, T) == pytest.approx(H, rel=2e-3)
    assert wt.height_at(t, np.where(np.abs(t - 3) < 0.2, 0.03, np.nan), None) == pytest.approx(0.03)
    d = 0.01
    x, y = np.meshgrid(np.arange(0.005, 1.0, d), np.arange(0.005, 0.2, d))
    pos = np.column_stack([x.ravel(), y.ravel()])
    pos = pos[pos[:, 1] > 0.1 * pos[:, 0]]                     # a slope: y > 0.1 x
    np.testing.assert_allclose(wt.still_depth_m(pos, [0.105, 0.505, 2.0], d), [0.19, 0.15, 0.0], atol=1e-12)


@pytest.mark.parametrize("override, words", [
    ("wavemaker.target_x_m=0.1", "behind the paddle"),
    ("wavemaker.target_x_m=3.5", "outside the tank"),
])
def test_bad_wave_targets(override, words):
    from mpsfloe.config import CaseError, load_case
    with pytest.raises(CaseError, match=words):
        load_case("solitary_wave", [override])
    with pytest.raises(CaseError, match="not \"still\""):
        load_case("solitary_wave", ["wavemaker.target_x_m=2.0", 'wavemaker.wave="still"'])
    with pytest.raises(CaseError, match="order = 2 is for"):
        load_case("solitary_wave", ["wavemaker.order=2"])


def test_a_wave_target_outside_the_tank_exits_2_with_one_line(tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "mpsfloe", "run", "solitary_wave", "--out", str(tmp_path / "r"),
                        "--set", "wavemaker.target_x_m=3.5"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "outside the tank" in r.stderr


def test_mpsfloe_check_describes_the_wave_target_and_its_breaking():
    """`mpsfloe check` says the paddle's motion, the depths, the shoaling estimate and how
    the height will be found, and warns when the asked height breaks where it is asked
    for (0.78 h)."""
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "mpsfloe", "check", "tank_spilling", "--set", "wavemaker.target_x_m=3.0",
                        "--set", "wavemaker.height_m=0.15"], capture_output=True, text=True)
    assert r.returncode == 0 and "still depth 0.250 m" in r.stdout and "calibration runs" in r.stdout
    assert "wavemaker: single cnoidal wave H = 0.15 m, T = 1 s" in r.stdout      # the paddle's motion
    assert "breaking limit at the target" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "mpsfloe", "check", "tank_spilling", "--set", "wavemaker.target_x_m=3.0",
                        "--set", "wavemaker.height_m=0.21"], capture_output=True, text=True)
    assert "breaking limit at the target, 0.78 h = 0.1950 m" in r.stderr


def test_a_wave_target_where_there_is_no_water(tmp_path):
    from mpsfloe.config import load_case
    from mpsfloe.wave_target import find_paddle_height
    case, _ = load_case("solitary_wave", ["fluid_regions.0.x_max_m=2.0", "wavemaker.target_x_m=2.5"])
    with pytest.raises(ValueError, match="no water"):
        find_paddle_height(case, tmp_path)


def test_next_paddle_height_of_the_calibration():
    """Proportional after one run; the secant after two, exact for a response linear in
    the paddle height with an offset (a loss that does not scale); proportional again
    when the last two runs disagree in sign (noise)."""
    from mpsfloe.wave_target import next_paddle_height
    response = lambda p: 0.45 * p - 0.002          # noqa: E731
    runs = [{"paddle_height_m": 0.045, "measured_m": response(0.045)}]
    p = next_paddle_height(runs, 0.045)
    assert p == pytest.approx(0.045 * 0.045 / response(0.045))
    runs.append({"paddle_height_m": p, "measured_m": response(p)})
    assert response(next_paddle_height(runs, 0.045)) == pytest.approx(0.045, rel=1e-12)
    noisy = [{"paddle_height_m": 0.05, "measured_m": 0.052}, {"paddle_height_m": 0.048, "measured_m": 0.054}]
    assert next_paddle_height(noisy, 0.05) == pytest.approx(0.048 * 0.05 / 0.054)


class _StubRun:
    """Stands in for a Simulation in the calibration: writes a target gauge record whose
    crest is response(paddle height), a sech^2 crest at 1.5 s with particle-like noise
    of 0.3 mm, and case.json / summary.json as a run does."""
    response = staticmethod(lambda p: 0.8 * p - 4.0 * p ** 2)
    runs = []

    def __init__(self, case, out_dir):
        self.case, self.out = case, out_dir

    def run(self, progress=False):
        import json
        w = self.case.wavemaker
        _StubRun.runs.append((w.paddle_height_m, self.case.bodies, self.case.time.end_time_s))
        t = np.arange(0.0, self.case.time.end_time_s, 0.01)
        rng = np.random.default_rng(len(_StubRun.runs))
        eta = self.response(w.paddle_height_m) / np.cosh(3.0 * (t - 1.5)) ** 2 + 3e-4 * rng.standard_normal(t.size)
        rows = "".join(f"{tt:.2f},target,{w.target_x_m},{e:.6f}\n" for tt, e in zip(t, eta))
        (self.out / "gauges.csv").write_text("time_s,gauge,x_m,eta_m\n" + rows)
        (self.out / "case.json").write_text(json.dumps(self.case.model_dump(mode="json")))
        (self.out / "summary.json").write_text(json.dumps({"simulated_time_s": self.case.time.end_time_s}))
        return {}


def test_the_calibration_loop_finds_the_paddle_height(tmp_path, monkeypatch):
    """wave_target.find_paddle_height with the runs stubbed (the loop, not the MPS): a
    target response that is nonlinear in the paddle height is met within the tolerance in
    at most the allowed runs, with the bodies left out and the window long enough for
    the crest; the record, case.json's paddle height and report_target after the main
    run agree. A target beyond reach is capped at the paddle's bound (for a single wave
    above the breaking height at the paddle: wave_target.paddle_height_bound_m), with a
    warning that gives the height the cap reaches; a paddle whose higher wave reads lower
    at the target (it breaks) stops the loop."""
    import json
    import mpsfloe.simulation
    from mpsfloe.config import load_case
    from mpsfloe.wave_target import find_paddle_height, report_target
    monkeypatch.setattr(mpsfloe.simulation, "Simulation", _StubRun)
    _StubRun.runs = []
    case, _ = load_case("solitary_wave", ["wavemaker.target_x_m=2.0", "wavemaker.height_m=0.03",
                                          "particles.spacing_m=0.02"])
    found, record = find_paddle_height(case, tmp_path, say=lambda line: None)
    assert record["within_tolerance"] and 2 <= len(record["runs"]) <= 3
    assert abs(_StubRun.response(found.wavemaker.paddle_height_m) / 0.03 - 1) < 0.02
    assert all(bodies == [] and end > 1.8 for _, bodies, end in _StubRun.runs)
    assert json.loads((tmp_path / "wave_target.json").read_text())["paddle_height_m"] == found.wavemaker.paddle_height_m
    _StubRun(found, tmp_path).run()                      # the main run
    out = report_target(tmp_path)
    assert out["ratio"] == pytest.approx(1.0, abs=0.03) and "wave_target" in json.loads((tmp_path / "summary.json").read_text())
    assert out["passed"]
    short = found.model_copy(update={"time": found.time.model_copy(update={"end_time_s": 1.0})})
    _StubRun(short, tmp_path).run()                      # a run that ends before the crest arrives
    assert not report_target(tmp_path)["passed"]
    again, none = find_paddle_height(found, tmp_path)    # a resumed run: found already
    assert none is None and again is found
    too_high, _ = load_case("solitary_wave", ["wavemaker.target_x_m=2.0", "wavemaker.height_m=0.06",
                                              "particles.spacing_m=0.02"])
    lines = []
    monkeypatch.setattr(_StubRun, "response", staticmethod(lambda p: 0.1 * p))      # a lossy tank
    capped, record = find_paddle_height(too_high, tmp_path / "x", say=lines.append)
    # a single wave may be asked past the breaking limit at the paddle, up to its bound:
    # here twice the depth (the stroke, 0.65 m, stays far short of the target)
    assert record["paddle_height_bound_m"] == pytest.approx(0.4)
    assert record["breaking_height_at_paddle_m"] < 0.4
    assert capped.wavemaker.paddle_height_m == pytest.approx(0.4)
    assert "reached its bound (0.4000 m: twice the depth" in record["warning"]
    assert any(line.startswith("warning") for line in lines)
    assert record["measured_m"] == pytest.approx(0.04, abs=1e-3)
    assert f"{record['measured_m']:.4f} m there" in record["warning"]
    monkeypatch.setattr(_StubRun, "response", staticmethod(lambda p: 0.5 * p if p < 0.08 else 0.08 - 0.5 * p))
    broken, record = find_paddle_height(too_high, tmp_path / "z", say=lines.append)   # breaks past 0.08 m
    assert record["breaks_at_the_paddle"] and "a higher paddle made a lower wave" in record["warning"]
    assert broken.wavemaker.paddle_height_m == pytest.approx(0.06) and len(record["runs"]) == 2
    shoaled, record = find_paddle_height(too_high.model_copy(update={"wavemaker": too_high.wavemaker.model_copy(
        update={"target_method": "shoaling", "height_m": 0.2})}), tmp_path / "y", say=lines.append)
    assert record["runs"] == [] and "breaks at the paddle" in record["warning"]


def _packet(t, amplitude=0.02, period=0.8, centre=3.0, width=0.5):
    """A wave group at the paddle: a Gaussian envelope over a carrier of the given period."""
    return amplitude * np.exp(-((t - centre) / width) ** 2) * np.cos(2 * math.pi * (t - centre) / period)


def test_elevation_paddle_rebuilds_its_target_record():
    """wave = "elevation" (eq. L1 for a record): a wave group given as the elevation at the
    paddle is rebuilt from the paddle's own motion by linear theory to 1e-3 of its
    amplitude; a record that starts moving at once is warned about; Goring's law for a
    long, low crest has the stroke c / h times the crest's integral (mass)."""
    h = 0.3
    t = np.arange(0.0, 6.0, 0.01)
    eta = _packet(t)
    motion = waves.elevation_paddle(t, eta, h)
    assert motion.warning is None and "linear" in motion.description
    dt = 0.002
    grid = np.arange(0.0, 8.0, dt)
    u = np.array([motion.velocity(x) for x in grid])
    rebuilt = waves.linear_paddle_elevation(u, dt, h)
    assert np.abs(rebuilt - _packet(grid)).max() < 1e-3 * 0.02
    abrupt = waves.elevation_paddle(t, _packet(t, centre=0.6), h)
    assert "still stretch" in abrupt.warning
    long_crest = 0.005 / np.cosh((t - 3.0) / 0.6) ** 2
    goring = waves.elevation_paddle(t, long_crest, h, theory="long_wave")
    c = math.sqrt(9.81 * h)
    assert goring.stroke_m == pytest.approx(c / h * np.trapezoid(long_crest / (1 + long_crest / h), t), rel=0.02)


def test_elevation_wave_from_a_case_file(tmp_path):
    from mpsfloe.boundaries import paddle_motion
    from mpsfloe.config import load_case
    t = np.arange(0.0, 6.0, 0.01)
    (tmp_path / "eta.csv").write_text("time_s,eta_m\n" + "".join(f"{a:.2f},{b:.6f}\n" for a, b in zip(t, _packet(t))))
    case, _ = load_case("solitary_wave", ['wavemaker.wave="elevation"', f'wavemaker.file="{tmp_path / "eta.csv"}"'])
    motion = paddle_motion(case.wavemaker, 9.81)
    assert "eta.csv" in motion.description and motion.max_speed_m_s > 0
    (tmp_path / "bad.csv").write_text("time_s,displacement_m\n0,0\n1,0\n")
    with pytest.raises(ValueError, match="time_s,eta_m"):
        paddle_motion(case.wavemaker.model_copy(update={"file": str(tmp_path / "bad.csv")}), 9.81)


def test_focused_group_focuses_by_linear_theory():
    """eq. (F1): the group's components add up to A at the focus and time. The paddle
    made from the group's record at the paddle (wave = "elevation", tapered ends) makes,
    by linear propagation of its own motion, the focus that linear theory gives for that
    record, to 1e-3 of A and at t_f (the taper itself moves the crest by about 1 %, so
    the record's own propagation, not the untapered sum, is the reference)."""
    h, A, xf, tf = 0.2, 0.03, 1.5, 5.0
    t = np.arange(0.0, 8.0, 0.005)
    args = (A, 0.7, 1.3, 24, h, xf, tf)
    focus = waves.focused_group(t, xf, *args)
    assert focus.max() == pytest.approx(A, rel=1e-9) and t[focus.argmax()] == pytest.approx(tf, abs=0.005)
    late = t >= 1.0                                        # a still second, then the tapered group
    record = np.zeros_like(t)
    record[late] = waves.tapered(t[late], waves.focused_group(t[late], 0.0, *args), 1.0)
    assert record[late][0] == 0.0 and record[-1] == pytest.approx(0.0, abs=1e-9)
    motion = waves.elevation_paddle(t, record, h)
    assert motion.warning is None
    dt = 0.002
    grid = np.arange(0.0, 8.0, dt)
    at_focus = waves.linear_elevation_at(xf, np.array([motion.velocity(x) for x in grid]), dt, h)
    expected = waves.linear_elevation_at(xf, waves.linear_paddle_velocity(np.interp(grid, t, record), dt, h), dt, h)
    assert np.abs(at_focus - expected).max() < 1e-3 * A
    assert grid[at_focus.argmax()] == pytest.approx(tf, abs=0.01)
    assert at_focus.max() > 0.9 * A                        # still a focus: the taper cut only the tails


def test_an_ensemble_shares_one_paddle_height_per_grid_point(tmp_path, monkeypatch):
    """The members of an ensemble with a wave target get the paddle height found once for
    their grid point (the runs stubbed), so they differ only in their perturbation; the
    command run again reuses it without calibrating."""
    import mpsfloe.simulation
    from mpsfloe.ensemble.plan import Perturbation, plan
    from mpsfloe.wave_target import shared_paddle_heights
    monkeypatch.setattr(mpsfloe.simulation, "Simulation", _StubRun)
    _StubRun.runs = []
    sets = ["wavemaker.target_x_m=2.0", "wavemaker.height_m=0.03", "particles.spacing_m=0.02"]
    members = plan("solitary_wave", tmp_path, 3, sets, [("wavemaker.height_m", [0.03, 0.025])], Perturbation(0.001, 0.0))
    shared = shared_paddle_heights(members, "solitary_wave", say=lambda line: None)
    heights = {}
    for m in shared:
        value = float(next(o for o in m.overrides if o.startswith("wavemaker.paddle_height_m=")).split("=")[1])
        heights.setdefault(m.point, set()).add(value)
        assert m.setup["wavemaker"]["paddle_height_m"] == value
    assert all(len(v) == 1 for v in heights.values()) and len(heights) == 2
    calibrated = len(_StubRun.runs)
    assert 2 <= calibrated <= 2 * 3
    again = shared_paddle_heights(members, "solitary_wave", say=lambda line: None)
    assert len(_StubRun.runs) == calibrated and [m.overrides for m in again] == [m.overrides for m in shared]


def test_kinematic_breaking_of_a_crest_on_a_lattice():
    """crest_kinematics finds a solitary crest on a particle lattice (its top, its still
    depth on a sloping bed) and compares the water's speed with the crest's speed
    sqrt(g (h + H)): the long-wave velocity c eta / (h + eta) stays below it; the same crest
    with its water at 1.1 c breaks."""
    from mpsfloe.validation import crest_kinematics
    d, h, H, x_c, g = 0.01, 0.3, 0.12, 1.5, 9.81
    c = math.sqrt(g * (h + H))

    def bed(x):
        return np.where(x < 1.0, 0.0, 0.05 * (x - 1.0))

    kappa = math.sqrt(3 * H / (4 * h ** 3))
    x = np.arange(0.5 * d, 3.0, d)
    eta = H / np.cosh(kappa * (x - x_c)) ** 2
    columns = [(xi, yj) for xi, e, b in zip(x, eta, bed(x))
               for yj in np.arange(0.5 * d, h + e - 0.5 * d + 1e-9, d) if yj > b]
    pos = np.array(columns)
    eta_at = H / np.cosh(kappa * (pos[:, 0] - x_c)) ** 2
    depth_at = h - bed(pos[:, 0])
    vel = np.zeros_like(pos)
    vel[:, 0] = c * eta_at / (depth_at + eta_at)
    row = crest_kinematics(pos, vel, 0.2, 2.8, h, bed, d, g)
    assert abs(row["x_m"] - x_c) <= d and H - d - 1e-9 <= row["eta_m"] <= H + 1e-9   # the lattice's top
    assert row["depth_m"] == pytest.approx(h - 0.05 * (row["x_m"] - 1.0), abs=1e-9)
    assert row["ratio"] == pytest.approx(H / (h - 0.025 + H) * c / row["c_m_s"], rel=0.05)
    assert row["ratio"] < 1.0
    vel[:, 0] *= 1.1 * (row["c_m_s"] / row["u_m_s"])
    assert crest_kinematics(pos, vel, 0.2, 2.8, h, bed, d, g)["ratio"] == pytest.approx(1.1)


def test_flume_second_harmonic_of_a_synthetic_record(tmp_path):
    """validation.flume_second_harmonic on gauge records made by hand: a first harmonic
    decaying along the flume at 0.4 /m, a bound second harmonic of 0.8 times the Stokes
    wave's B2 / a^2 locked to it, and a free second harmonic of 0.05 H travelling at its
    own k2 (omega2^2 = g k2 tanh k2 h): the bound ratio and the free height come back to
    1e-3, with no residual, from the gauges the free harmonic has reached (c_g(2 omega)
    (start - ramp) from the paddle's face); a window past the record's end is refused."""
    import csv
    import json
    from mpsfloe.validation import SECOND_HARMONIC_GAUGES_M, flume_second_harmonic
    H, T, h = 0.045, 1.0, 0.2
    k, k2 = waves.linear_wavenumber(T, h), waves.linear_wavenumber(T / 2, h)
    omega = 2 * math.pi / T
    stokes = waves.stokes_bound_second_m(H, k, h) / (H / 2) ** 2
    (tmp_path / "case.json").write_text(json.dumps({
        "wavemaker": {"depth_m": h, "height_m": H, "period_s": T, "order": 2, "x_m": 0.3, "ramp_periods": 1.0},
        "particles": {"spacing_m": 0.01}, "mps": {"scheme": "standard"}}))
    t = np.arange(0.0, 9.5, 0.005)
    with open(tmp_path / "gauges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "gauge", "x_m", "eta_m"])
        for i, x in enumerate(SECOND_HARMONIC_GAUGES_M):
            z1 = 0.4 * H * np.exp(-0.4 * x - 1j * k * x)
            z2 = 0.8 * stokes * z1 ** 2 + 0.025 * H * np.exp(-1j * (k2 * x - 0.4))
            eta = np.real(z1 * np.exp(1j * omega * t) + z2 * np.exp(2j * omega * t))
            for tt, e in zip(t, eta):
                w.writerow([f"{tt:.3f}", f"G{i}", x, e])
    r = flume_second_harmonic(tmp_path, periods=4, start_s=5.0)
    reach = waves.group_velocity_m_s(T / 2, h) * (5.0 - 1.0 * T)      # 1.59 m from the face at 0.3 m
    assert r["x_m"] == [x for x in SECOND_HARMONIC_GAUGES_M if x - 0.3 <= reach] and len(r["x_m"]) == 15
    assert r["bound_over_stokes"] == pytest.approx(0.8, abs=1e-3)
    assert r["free_height_rel"] == pytest.approx(0.05, abs=1e-3)
    assert r["residual_rel"] < 1e-3 and r["order"] == 2
    assert r["first_height_rel"][0] == pytest.approx(0.8 * math.exp(-0.4 * SECOND_HARMONIC_GAUGES_M[0]), rel=1e-3)
    with pytest.raises(ValueError, match="past the record's end"):
        flume_second_harmonic(tmp_path, periods=5, start_s=5.0)


def test_second_harmonic_against_first_order_of_synthetic_records(tmp_path):
    """validation.second_harmonic_against_first_order on two records made by hand at 28
    gauges: an incident first harmonic damped at 0.05 /m with a 5 % reflection, a bound
    second harmonic locked to the incident train, and a free one damped at 0.2 /m whose
    second-order run carries a tenth of the first-order run's, turned by 0.3 rad: the
    free share, the fitted free wavenumber and damping, the incident height and the
    reflection at the paddle's face, and the second-order motion's own free wave (F2 - F1,
    its size against |F1| and its phase against -F1) come back."""
    import csv
    import json
    from mpsfloe.validation import second_harmonic_against_first_order
    H, T, h = 0.049, 1.2, 0.2
    k, k2 = waves.linear_wavenumber(T, h), waves.linear_wavenumber(T / 2, h)
    omega = 2 * math.pi / T
    x = np.round(0.4 + 0.1 * np.arange(28), 2)
    t = np.arange(0.0, 16.0, 0.01)
    inc = 0.48 * H * np.exp(-1j * (k - 0.05j) * x)
    ref = 0.05 * 0.48 * H * np.exp(1j * (k + 0.05j) * (x - x[-1]))
    f1 = 0.06 * H * np.exp(-1j * (k2 - 0.2j) * x)
    for run, share in (("one", 1.0), ("two", 0.1 * np.exp(0.3j))):
        d = tmp_path / run
        d.mkdir()
        (d / "case.json").write_text(json.dumps({
            "wavemaker": {"depth_m": h, "height_m": H, "period_s": T, "order": 1 if run == "one" else 2, "x_m": 0.3,
                          "ramp_periods": 2.0, "second_order_theory": "full"},
            "particles": {"spacing_m": 0.01}, "mps": {"scheme": "refined"}}))
        z2 = 2.5 * inc ** 2 + share * f1
        with open(d / "gauges.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time_s", "gauge", "x_m", "eta_m"])
            for i, xi in enumerate(x):
                eta = np.real((inc[i] + ref[i]) * np.exp(1j * omega * t) + z2[i] * np.exp(2j * omega * t))
                w.writerows([f"{tt:.2f}", f"G{i}", xi, e] for tt, e in zip(t, eta))
    r = second_harmonic_against_first_order(tmp_path / "one", tmp_path / "two", 8.0, 6)
    assert r["free_share"] == pytest.approx(0.1, abs=1e-3)
    assert r["free_wavenumber_rel"] == pytest.approx(1.0, abs=1e-3) and r["free_decay_1_m"] == pytest.approx(0.2, abs=1e-3)
    assert r["first"]["free_height_rel"] == pytest.approx(0.12 * math.exp(-0.2 * 0.3), rel=1e-3)
    assert r["first"]["reflection"] == pytest.approx(0.05, abs=1e-3)
    assert r["first"]["incident_rel"] == pytest.approx(0.96 * math.exp(-0.05 * 0.3), rel=1e-3)
    own = 0.1 * np.exp(0.3j) - 1.0
    assert r["second_order_free_over_needed"] == pytest.approx(abs(own), rel=1e-3)
    assert r["second_order_phase_error_deg"] == pytest.approx(math.degrees(np.angle(-own)), abs=0.1)
    assert r["first"]["residual_rel"] < 1e-4 and r["second"]["residual_rel"] < 1e-4
    # validate's reading of each paddle (second_order_readings): the same numbers, the share
    # only for the second-order paddle
    from mpsfloe.validation import second_order_readings
    out = second_order_readings({"order 1": tmp_path / "one", "order 2, full theory": tmp_path / "two"}, 8.0, 6)
    one, two = (out[n]["against_first_order"] for n in ("order 1", "order 2, full theory"))
    assert "free_share" not in one and one["free_height_rel"] == pytest.approx(r["first"]["free_height_rel"])
    assert two["free_share"] == pytest.approx(r["free_share"]) and two["gauges"] == 28
    assert two["own_free_over_needed"] == pytest.approx(abs(own), rel=1e-3)
    assert len(out["order 1"]["x_m"]) == 28      # the free harmonic has reached every gauge by 8 s


def test_second_harmonic_split_standard_error_is_the_scatter():
    """validation.second_harmonic_split's standard error of |F|: over 2,000 draws of a
    complex noise of 1 mm rms added to a bound and a free second harmonic at six gauges,
    the scatter of the fitted |F| is the mean standard error the fit reports, within 10 %."""
    from mpsfloe.validation import second_harmonic_split
    h, T = 0.2, 1.4
    k, k2 = waves.linear_wavenumber(T, h), waves.linear_wavenumber(T / 2, h)
    x = np.arange(0.5, 1.6, 0.2)
    z1 = 0.025 * np.exp(-0.2 * x - 1j * k * x)
    z2 = 3.0 * z1 ** 2 + 0.002 * np.exp(-1j * k2 * x)
    rng = np.random.default_rng(3)
    free, se = [], []
    for _ in range(2000):
        noise = 1e-3 * (rng.standard_normal(x.size) + 1j * rng.standard_normal(x.size)) / math.sqrt(2)
        fit = second_harmonic_split(x, z1, z2 + noise, k2)
        free.append(abs(fit["free_m"]))
        se.append(fit["free_standard_error_m"])
    assert np.mean(free) == pytest.approx(0.002, rel=0.05)
    assert np.std(free) == pytest.approx(np.mean(se), rel=0.1)


def test_solitary_fit_of_a_synthetic_record(tmp_path):
    """validation.solitary_fit on gauge records made by hand: a solitary wave of H/h = 0.1
    on 0.4 m, 0.9 H high at every gauge, passing at 0.97 of theory's celerity, on a level
    raised 5 mm, with a noise of +-3 mm, the last gauge's record ending 0.7 s after its
    crest as the run's does: the height comes back within 2 % of 0.9 H (the noise moves
    it by about 1 %), the crest speed within 1 % of 0.97 c (the largest sample would read
    the height about a fifth high)."""
    import csv
    import json
    from mpsfloe.validation import LOW_SOLITARY_GAUGES_M, solitary_fit
    H, h = 0.04, 0.4
    k, c = waves.solitary_kappa(H, h), waves.solitary_celerity(H, h)
    (tmp_path / "case.json").write_text(json.dumps({"wavemaker": {"depth_m": h, "height_m": H, "x_m": 0.3},
                                                    "fluid": {"gravity_m_s2": 9.81},
                                                    "particles": {"spacing_m": 0.01}}))
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 6.0, 0.01)
    with open(tmp_path / "gauges.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "gauge", "x_m", "eta_m"])
        for n, x in enumerate(LOW_SOLITARY_GAUGES_M):
            eta = 0.9 * H / np.cosh(k * c * (t - 2.8 - (x - 0.3) / (0.97 * c))) ** 2 + 0.005
            eta += rng.uniform(-0.003, 0.003, t.size)
            for tt, e in zip(t, eta):
                w.writerow([f"{tt:.2f}", f"S{n + 1}", x, e])
    r = solitary_fit(tmp_path)
    for gauge in r["gauges"].values():
        assert gauge["height_rel"] == pytest.approx(0.9, rel=0.02)
        assert gauge["offset_m"] == pytest.approx(0.005, abs=5e-4)
    assert r["crest_speed_m_s"] == pytest.approx(0.97 * c, rel=0.01)


def test_group_velocity_limits():
    """waves.group_velocity_m_s: sqrt(g h) for a long wave (kh = 0.01) and half the phase
    speed g / omega in deep water (kh = 10), to 1e-4."""
    h = 0.2
    long_T = 2 * math.pi / (0.01 / h * math.sqrt(9.81 * h))        # kh = 0.01
    assert waves.group_velocity_m_s(long_T, h) == pytest.approx(math.sqrt(9.81 * h), rel=1e-4)
    deep_T = 2 * math.pi / math.sqrt(9.81 * 10.0 / h)               # kh = 10 (tanh = 1)
    assert waves.group_velocity_m_s(deep_T, h) == pytest.approx(9.81 * deep_T / (4 * math.pi), rel=1e-4)
