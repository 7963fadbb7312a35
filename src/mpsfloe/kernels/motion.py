"""The explicit updates of the time step (step.py) and the step's largest speed, each one
pass over the particles.

They do what the numpy lines `pos[moving] += vel[moving] * dt` would, with the same
arithmetic in the same order (so the same result, bit for bit), without the masked
gathers and scatters: those took 1.3 ms for the predictor and 2.2 ms for the correction
a step in `channel_current` (17,500 particles), against some 20 us here.

moves: each particle's role flags (state.roles) and the MOVES bit, so the mask is read
in the loop."""
import math

from numba import njit, prange


@njit(parallel=True, cache=True)
def predict(vel_m_s, pos_m, acc_m_s2, role, moves, dt_s, half_drift):
    """u* = u + dt a for every particle, and for the moving ones the predicted position:
    r* = r + dt u* (eq. 1, time.integrator = "euler"), or with half_drift
    (time.integrator = "verlet") r* = r + (dt/2) u, the half drift with the step's start
    velocity, before u* = u + dt a."""
    for i in prange(vel_m_s.shape[0]):
        if half_drift and role[i] & moves:
            for k in range(2):
                pos_m[i, k] += 0.5 * dt_s * vel_m_s[i, k]
        for k in range(2):
            vel_m_s[i, k] += acc_m_s2[i, k] * dt_s
        if not half_drift and role[i] & moves:
            for k in range(2):
                pos_m[i, k] += vel_m_s[i, k] * dt_s


@njit(parallel=True, cache=True)
def correct(vel_m_s, pos_m, grad_Pa_m, density_kg_m3, role, moves, dt_s, half_drift):
    """u = u* - dt grad p / rho for the moving particles, and their position
    r = r* - dt^2 grad p / rho (eq. 2, time.integrator = "euler"), or with half_drift
    (time.integrator = "verlet") r = r* + (dt/2) u, the second half drift with the new
    velocity."""
    for i in prange(vel_m_s.shape[0]):
        if role[i] & moves:
            for k in range(2):
                a = -grad_Pa_m[i, k] / density_kg_m3[i]
                vel_m_s[i, k] += a * dt_s
                if half_drift:
                    pos_m[i, k] += 0.5 * dt_s * vel_m_s[i, k]
                else:
                    pos_m[i, k] += a * dt_s * dt_s


@njit(parallel=True, cache=True)
def max_speed_m_s(vel_m_s, role, moves):
    """The largest speed of the moving particles (0 for none)."""
    n = vel_m_s.shape[0]
    best = 0.0
    for i in prange(n):
        if role[i] & moves:
            best = max(best, vel_m_s[i, 0] * vel_m_s[i, 0] + vel_m_s[i, 1] * vel_m_s[i, 1])
    return math.sqrt(best)
