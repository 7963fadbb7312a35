"""The constants of a case's model in SI units: radii, lattice constants, fluid, contact.

The lattice constants (n0 at each radius, the Laplacian's lambda) are summed over the
arrangement the fluid starts on (Case.fluid_arrangement): the square lattice, or the
hexagonal arrangement whose number density at re_nd is the square lattice's.

The model's choices (which source term, which gradient, ...) are not here: each is a
stage of the scheme (scheme.py) that owns its options.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mpsfloe.kernels.operators import hexagonal_spacing_d, lattice_constants

if TYPE_CHECKING:
    from mpsfloe.config import Case


@dataclass(frozen=True)
class Model:
    spacing_m: float
    arrangement: str        # the fluid's start arrangement, "square" or "hexagonal" (its lattice sums)
    lattice_a_d: float      # its neighbour distance in spacings (1 for the square lattice)
    re_nd_m: float          # radius of number density and gradient
    re_lap_m: float         # radius of the Laplacian (viscosity, PPE)
    n0_nd: float            # reference number density at re_nd (eq. 5)
    n0_lap: float           # reference number density at re_lap
    lambda_lap_m2: float    # lambda of the Laplacian model at re_lap (eq. 3)
    nu_m2_s: float
    gravity_m_s2: np.ndarray
    fluid_density_kg_m3: float
    neighbor_skin_m: float
    body_contact: bool = True         # body-level contact after the final projection
    contact_distance_m: float = 0.0
    contact_restitution: float = 0.2
    contact_friction: float = 0.0     # Coulomb's mu between bodies and between a body and a wall
    contact_before_pressure: bool = False   # also on the provisional rigid state, before the PPE
    half_drift: bool = False          # time.integrator = "verlet": the PPE at the half-step positions

    @classmethod
    def from_case(cls, case: Case) -> "Model":
        d = case.particles.spacing_m
        m = case.mps
        arrangement = case.fluid_arrangement
        a_d = hexagonal_spacing_d(m.radius_number_density_d) if arrangement == "hexagonal" else 1.0
        n0_nd, _ = lattice_constants(m.radius_number_density_d, arrangement, a_d)
        n0_lap, lam = lattice_constants(m.radius_laplacian_d, arrangement, a_d)
        return cls(
            spacing_m=d, arrangement=arrangement, lattice_a_d=a_d,
            re_nd_m=m.radius_number_density_d * d,
            re_lap_m=m.radius_laplacian_d * d,
            n0_nd=n0_nd, n0_lap=n0_lap, lambda_lap_m2=lam * d * d,
            nu_m2_s=case.fluid.kinematic_viscosity_m2_s,
            gravity_m_s2=np.array([0.0, -case.fluid.gravity_m_s2]),
            fluid_density_kg_m3=case.fluid.density_kg_m3,
            neighbor_skin_m=0.6 * d,
            body_contact=case.body_model.contact == "rigid",
            contact_distance_m=case.body_model.contact_distance_d * d,
            contact_restitution=case.body_model.contact_restitution,
            contact_friction=case.body_model.contact_friction,
            contact_before_pressure=case.body_model.contact_stage == "before_and_after_pressure",
            half_drift=case.time.integrator == "verlet",
        )

    @property
    def position_weight(self) -> float:
        """The share of dt^2 grad p / rho by which the correction moves a particle: 1 for
        the euler integrator (eq. 2), 1/2 for verlet's half drift with the new velocity.
        The PPE's density terms are divided by it (scheme.DensitySource, step.advance)."""
        return 0.5 if self.half_drift else 1.0

    @property
    def list_radius_m(self) -> float:
        return self.re_lap_m + self.neighbor_skin_m
