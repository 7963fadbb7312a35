"""The passive absorbing beach (damping_zones): its rate profile and its action on a
particle set (no simulation)."""
import numpy as np
import pytest

from mpsfloe.boundaries import DampingZones, damping_rate_1_s
from mpsfloe.config import CaseError, load_case
from mpsfloe.state import FLUID, WALL, Particles


def test_rate_rises_as_the_square_from_the_start_to_the_end_of_the_zone():
    x = np.array([0.0, 3.0, 3.5, 4.0, 4.5])
    np.testing.assert_allclose(damping_rate_1_s(x, 3.0, 4.0, 10.0), [0.0, 0.0, 2.5, 10.0, 10.0])
    np.testing.assert_allclose(damping_rate_1_s(x, 4.0, 3.0, 10.0), [10.0, 10.0, 2.5, 0.0, 0.0])


def test_zone_damps_fluid_velocities_exactly_over_a_step_and_leaves_walls_alone():
    pos = np.array([[2.0, 0.1], [3.5, 0.1], [4.2, 0.1], [3.5, -0.01]])
    s = Particles.from_arrays(pos, np.array([FLUID, FLUID, FLUID, WALL]), np.full(4, 1000.0),
                              vel_m_s=np.ones((4, 2)))
    case, _ = load_case("hydrostatic", ["damping_zones=[{x_start_m = 0.3, x_end_m = 0.4}]"])
    zone = case.damping_zones[0].model_copy(update={"x_start_m": 3.0, "x_end_m": 4.0, "strength_1_s": 10.0})
    DampingZones([zone]).before_step(s, 0.0, 0.01)
    np.testing.assert_allclose(s.vel_m_s[:, 0], [1.0, np.exp(-0.025), np.exp(-0.1), 1.0])
    np.testing.assert_allclose(s.vel_m_s[:, 1], s.vel_m_s[:, 0])


@pytest.mark.parametrize("zone, what", [("{x_start_m = 0.3, x_end_m = 0.7}", "lies outside the domain"),
                                        ("{x_start_m = 0.3, x_end_m = 0.3}", "must differ"),
                                        ("{x_start_m = 0.1, x_end_m = 0.3, strength_1_s = 0}", "strength_1_s")])
def test_bad_zones_are_refused_with_the_key(zone, what):
    with pytest.raises(CaseError, match=what):
        load_case("hydrostatic", [f"damping_zones=[{zone}]"])
