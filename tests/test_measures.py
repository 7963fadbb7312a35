"""The measures the validations take of their series (no simulation)."""
import numpy as np
import pytest

from mpsfloe.validation import roughness, running_mean


def test_running_mean_is_a_time_window_on_uneven_samples():
    t = np.array([0.0, 0.1, 0.15, 0.2, 0.5, 0.6])
    y = np.array([1.0, 2.0, np.nan, 4.0, 5.0, 9.0])
    # window 0.2 s: [t - 0.1, t + 0.1], NaN left out
    expected = [1.5, 7 / 3, 3.0, 3.0, 7.0, 7.0]
    assert running_mean(t, y, 0.2) == pytest.approx(expected)
    assert np.isnan(running_mean(t, np.full(6, np.nan), 0.2)).all()


def test_roughness_of_a_fast_wiggle_on_a_slow_ramp():
    """rms about the running mean: the amplitude / sqrt(2) of a wiggle much faster than
    the window, whatever the slow trend and the sampling."""
    rng = np.random.default_rng(1)
    t = np.sort(rng.uniform(0.0, 2.0, 20000))
    p = 1000.0 * t + 50.0 * np.sin(2 * np.pi * 200.0 * t)
    assert roughness(t, p, window_s=0.1, after_s=0.2) == pytest.approx(50.0 / np.sqrt(2), rel=0.03)
