"""The pressure step as a `Scheme` of named stages, each chosen in the case file.

A stage is a small unit that owns its options and calls its kernel. `step.advance`
calls the stages in the paper's order:

=============  ===================  ===========================================
stage          case key             does
=============  ===================  ===========================================
predictor      (fixed)              viscosity and gravity, explicitly (eq. 1)
filter         mps.velocity_filter  the predictor's particle-scale velocity filter (or none)
regulariser    mps.collision        keeps particles apart after the predictor
surface        mps.surface          the free surface: flagged (p = 0) or space potential particles
source         mps.source_term      the right-hand side b_i of the PPE
laplacian      mps.laplacian        the PPE operator's pair coefficients
gradient       mps.gradient         the pressure gradient of the correction (eq. 2)
=============  ===================  ===========================================

The standard scheme (Koshizuka & Oka 1996, what the seed used) is the composition
explicit / no filter / standard collision / threshold / density / standard / min_pressure.

Adding a scheme: write the stage (a class with `from_case`, the method its slot calls,
plus its kernel in kernels/, and `reads`: the [mps] options its from_case reads), and
register its name in STAGES below. The case schema takes its names from STAGES
(config/schema.py), so the new name is accepted in `[mps]` and an unknown one is refused
with the list of known ones; an option the case gives that none of its chosen stages
reads is refused with the stages that would read it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpsfloe.kernels.collision import collide, dynamic_stabilisation
from mpsfloe.kernels.operators import (LAPLACIAN_HIGHER_ORDER, LAPLACIAN_STANDARD,
                                       biharmonic_filter_acceleration, divergence_vector, gradient_from_minimum,
                                       gradient_scalar,
                                       gradient_split, gradient_split_paired,
                                       lattice_laplacian_density,
                                       number_density_rate, space_potential_extrapolated,
                                       space_potential_particles,
                                       strain_rate_magnitude, viscous_gravity_acceleration)
from mpsfloe.model import Model
from mpsfloe.state import FLUID, SURFACE


# -- predictor -----------------------------------------------------------------------
class ExplicitPredictor:
    """u* = u + dt ((nu + nu_t) <lap u> + g) for the particles that move (seed eq. 1,
    explicit part), with the standard Laplacian at re_lap, in pair form (equal and opposite
    forces, fluid-body pairs included: kernels.operators.viscous_gravity_acceleration). With
    fluid.turbulence = "sps" nu_t = (C_s Delta)^2 |S| from the fluid's strain rate, stored in
    the particles (turbulent_viscosity_m2_s, written to the VTU); else nu_t = 0."""

    def __init__(self, model: Model, smagorinsky_length_m: float | None = None):
        self.m = model
        self.sps_length_m = smagorinsky_length_m   # C_s Delta, None without turbulence

    @classmethod
    def from_case(cls, case, model: Model):
        f = case.fluid
        if f.turbulence == "sps":
            return cls(model, f.smagorinsky_constant * f.filter_width_d * case.particles.spacing_m)
        return cls(model)

    def acceleration(self, s, role, nlist) -> np.ndarray:
        m = self.m
        if self.sps_length_m is not None:
            strain = strain_rate_magnitude(s.pos_m, s.vel_m_s, role, s.body, nlist.near.ptr, nlist.near.idx,
                                           m.re_nd_m, m.n0_nd)
            s.turbulent_viscosity_m2_s = self.sps_length_m ** 2 * strain
        return viscous_gravity_acceleration(s.pos_m, s.vel_m_s, role, s.body, s.density_kg_m3,
                                            nlist.ptr, nlist.idx, m.re_lap_m, m.n0_lap, m.lambda_lap_m2,
                                            m.nu_m2_s, s.turbulent_viscosity_m2_s, m.fluid_density_kg_m3,
                                            m.gravity_m_s2[0], m.gravity_m_s2[1])


# -- velocity filter ---------------------------------------------------------------------
class NoFilter:
    """No velocity filter: the predictor's acceleration is viscosity and gravity alone."""

    reads = ()

    @classmethod
    def from_case(cls, case, model: Model):
        return cls()

    def add_acceleration(self, acc, s, role, nlist) -> None:
        pass


class BiharmonicFilter:
    """A fourth-order (biharmonic) filter of the fluid's velocity, added to the predictor's
    acceleration: a = -(r / 4) L(L(u)) with L(q)_i = sum_j (q_j - q_i) w_ij / n0 over the
    moving fluid particles within re_nd (kernels/operators.biharmonic_filter_acceleration).
    It takes out what lives at one or two spacings, the particle-scale jitter of the step,
    at up to r = mps.velocity_filter_rate_1_s a second, and leaves a mode of wavenumber k
    the rate r (lambda k^2 / 8)^2 (lambda ~ 1.4 d^2 at re_nd = 2.1 d): at r = 200 /s the
    particle-scale mode decays at 90 /s, a wave ten spacings long at about 1 /s, a wave a
    hundred spacings long at 1e-4 /s. Hyperviscosity of this kind is the spectral codes'
    and LES filters' way of removing grid-scale noise without a viscosity on the resolved
    flow; in pair form it keeps the fluid's momentum. Bodies and walls take no part (a
    floe's rigid motion is its own). At the free surface and beside walls L is one-sided
    and reads a smooth field's gradient, so there it acts on a wave as well (at 450 /s a
    solitary wave stands about a tenth high; docs/validation.md). Stable for r dt < 1 (the
    load check refuses more)."""

    reads = ("velocity_filter_rate_1_s",)

    def __init__(self, model: Model, rate_1_s: float):
        self.m = model
        self.rate_1_s = rate_1_s

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model, case.mps.velocity_filter_rate_1_s)

    def add_acceleration(self, acc, s, role, nlist) -> None:
        acc += biharmonic_filter_acceleration(s.pos_m, s.vel_m_s, role, s.body, nlist.near.ptr, nlist.near.idx,
                                              self.m.re_nd_m, self.m.n0_nd, self.rate_1_s)


# -- regulariser -----------------------------------------------------------------------
class Collision:
    """The close-pair collision of the Koshizuka lab's reference code (kernels/collision.py):
    approaching pairs closer than mps.collision_distance_d exchange momentum with
    restitution mps.restitution; positions move by the velocity change times w dt, w =
    Model.position_weight (1; 1/2 under the verlet integrator, whose second half drift
    carries the other half), so the step moves a particle by the change times dt either way."""

    reads = ("collision_distance_d", "restitution")

    def __init__(self, distance_m: float, restitution: float, position_weight: float = 1.0):
        self.distance_m = distance_m
        self.restitution = restitution
        self.position_weight = position_weight

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(case.mps.collision_distance_d * model.spacing_m, case.mps.restitution, model.position_weight)

    def apply(self, s, role, nlist, dt_s: float) -> None:
        vel_after = collide(s.pos_m, s.vel_m_s, s.density_kg_m3, role, s.body, nlist.near.ptr,
                            nlist.near.idx, self.distance_m, self.restitution)
        s.pos_m += (vel_after - s.vel_m_s) * (self.position_weight * dt_s)
        s.vel_m_s = vel_after


class DynamicStabilisation:
    """Dynamic stabilisation (DS; Tsuruta, Khayyer & Gotoh 2013, Comput. Fluids 82: 158):
    pairs closer than d_DS = mps.ds_distance_d x d are pushed apart to d_DS, momentum kept
    (kernels/collision.py: dynamic_stabilisation); 0.8 by default, OpenMPS's (1 - C) d at
    its Courant number C = 0.2, the largest fraction of d a particle moves in a step (a
    key of its own, so a smaller time.courant does not move the regulariser). Unlike the
    collision model it acts on positions whatever the pair's relative velocity, and
    it has no restitution to choose. The shift s comes with the velocity s / dt; the
    positions take w s at once (w = Model.position_weight: 1; 1/2 under the verlet
    integrator, whose second half drift adds the other half), so the step moves a
    particle by s either way (the whole s at once under verlet pushed 1.5 s, and at
    1 ms steps doubled the deep box's decay, docs/validation.md, "The time integrator")."""

    reads = ("ds_distance_d",)

    def __init__(self, distance_m: float, position_weight: float = 1.0):
        self.distance_m = distance_m
        self.position_weight = position_weight

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(case.mps.ds_distance_d * model.spacing_m, model.position_weight)

    def apply(self, s, role, nlist, dt_s: float) -> None:
        shift = dynamic_stabilisation(s.pos_m, s.density_kg_m3, role, s.body, nlist.near.ptr,
                                      nlist.near.idx, self.distance_m)
        s.pos_m += self.position_weight * shift
        s.vel_m_s += shift / dt_s


class NoRegulariser:
    """No regularisation of the particle positions."""

    reads = ()

    @classmethod
    def from_case(cls, case, model: Model):
        return cls()

    def apply(self, s, role, nlist, dt_s: float) -> None:
        pass


# -- surface -----------------------------------------------------------------------
class ThresholdSurface:
    """Free surface where n*_i < beta n0 (Koshizuka & Oka 1996), beta = mps.surface_threshold,
    for the particles with the SURFACE role."""

    reads = ("surface_threshold",)

    def __init__(self, n0: float, beta: float):
        self.n0 = n0
        self.beta = beta

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model.n0_nd, case.mps.surface_threshold)

    def detect(self, s, role, nlist) -> np.ndarray:
        return (s.number_density < self.beta * self.n0) & ((role & SURFACE) != 0)

    def virtual_particles(self, s, role, nlist, laplacian) -> None:
        """None: the surface is the flagged particles alone."""
        return None


@dataclass
class SpacePotential:
    """The space potential particles of one step: per particle the PPE coefficient a of
    its SPP (the Laplacian model's scale included) and whether it has one (n*_i < n0)."""
    laplacian_a: np.ndarray
    deficient: np.ndarray


class SpacePotentialSurface:
    """Space potential particles (SPP; Tsuruta, Khayyer & Gotoh 2015, Int. J. Comput. Fluid
    Dyn. 29: 100) in place of the surface flag: no particle is held at p = 0, so none
    switches between "surface" and "inside" from one step to the next. Every particle with
    the SURFACE role and n*_i < n0 has one virtual neighbour with p = 0 standing for the
    neighbours it lacks (kernels/operators.py: space_potential_particles): it enters the
    particle's PPE row on the diagonal, and the minimum-pressure gradient counts its p = 0
    in the neighbourhood minimum. Its n* < n0 is no compression, so its source is not the
    scheme's: mps.space_potential_source "zero" (n* replaced by max(n*, n0), the HS rate
    set to zero, as in OpenMPS: nothing holds the surface rows together) or "divergence"
    (b_i = -<div u*>_i / dt, the velocity-divergence source of the mixed form, Tanaka &
    Masunaga 2010: the deficient rows are kept from expanding or compressing without
    reading their deficit as a density error; mps.divergence_model as the mixed source's:
    the plain model reads a wave's horizontal strain at the one-sided surface rows as a
    divergence and the source resists it, "corrected" does not), with |<div u*>_i| held at
    mps.space_potential_divergence_limit_1_s (10 /s): the surface layer of still water
    moves at a few tenths of a per second, and the source keeps it together; splashes
    and closing cavities in a dam break reach hundreds, where the unlimited source, with
    the gradient it feeds, gave pressures of 20-80 kPa in particles with n*/n0 = 0.4-0.9
    and raised the water's energy by up to 10 % in one step (docs/validation.md).

    The antisymmetric gradient takes no SPP term: its sum over the real neighbours
    already gives 99 % of rho g at the top row of an exact hydrostatic lattice, and the
    SPP's pair term p_i + 0 would halve it (docs/validation.md).
    A particle far from the others (a splash) has the whole n0 as its SPP, so p = 0.

    mps.space_potential_pressure: "zero" (the paper's: the virtual neighbour at p = 0 at
    the missing sites, a spacing and more above a top-row particle) or "extrapolated"
    (the missing sites carry p_i extrapolated linearly to zero at the surface, half a
    spacing above the outermost particle: operators.space_potential_extrapolated; exact
    for hydrostatic rows, and in the tank about the same as "zero").

    mps.space_potential_blend = [lo, hi]: n* < n0 is a missing neighbourhood at the
    surface, but inside the water it is fluid expanded by the particles' disorder, which
    the paper's one-sided source never pulls back, so the water above the deep rows
    loosens and stands high (0.16 d in the hydrostatic tank; docs/validation.md). A
    deficient particle takes the space potential source where n*/n0 <= lo, the scheme's
    own source where n*/n0 >= hi, and chi b_scheme + (1 - chi) b_spp with
    chi = (n*/n0 - lo) / (hi - lo) between: continuous in n*, so no particle's source
    jumps as it crosses a threshold. The top row of a lattice has n*/n0 about 0.65-0.68,
    the second 0.98-0.99 (square) or 0.98 (hexagonal). [1, 1] is the paper's."""

    def __init__(self, model: Model, laplacian_code: int, extrapolated: bool = False,
                 divergence_source: bool = False, blend: tuple[float, float] = (1.0, 1.0),
                 divergence_limit_1_s: float = 10.0, corrected_divergence: bool = False):
        self.n0 = model.n0_nd
        self.corrected_divergence = corrected_divergence
        self.blend = blend
        self.divergence_limit_1_s = divergence_limit_1_s
        self.re_nd_m = model.re_nd_m
        self.divergence_source = divergence_source
        self.re_lap_m = model.re_lap_m
        self.spacing_m = model.spacing_m
        self.code = laplacian_code
        self.extrapolated = extrapolated
        # the square lattice's full sum, also under a hexagonal start (whose own is 1 % higher):
        # the hexagonal sum made every interior particle whose neighbourhood a fluctuation left
        # 1 % sparse deficient, with a virtual p = 0 neighbour, and the bed pressure of the
        # refined tank at rest ranged over 11 % of rho g H instead of 1.4 % (docs/physics.md)
        self.lap0 = lattice_laplacian_density(laplacian_code, model.re_lap_m, model.spacing_m)

    @staticmethod
    def reads(values) -> tuple[str, ...]:
        """The [mps] options this stage reads: the divergence source's two only where
        mps.space_potential_source = "divergence"."""
        own = ("space_potential_pressure", "space_potential_source", "space_potential_blend")
        if values["space_potential_source"] == "divergence":
            return (*own, "space_potential_divergence_limit_1_s", "divergence_model")
        return own

    @classmethod
    def from_case(cls, case, model: Model):
        m = case.mps
        divergence = {}
        if m.space_potential_source == "divergence":
            divergence = {"divergence_source": True, "divergence_limit_1_s": m.space_potential_divergence_limit_1_s,
                          "corrected_divergence": m.divergence_model == "corrected"}
        return cls(model, STAGES["laplacian"][1][m.laplacian].code, m.space_potential_pressure == "extrapolated",
                   blend=m.space_potential_blend, **divergence)

    def detect(self, s, role, nlist) -> np.ndarray:
        return np.zeros(s.count, dtype=bool)

    def virtual_particles(self, s, role, nlist, laplacian) -> SpacePotential:
        deficient = (s.number_density < self.n0) & ((role & SURFACE) != 0)
        if self.extrapolated:
            lap = space_potential_extrapolated(s.pos_m, deficient, nlist.ptr, nlist.idx, self.code,
                                               self.re_lap_m, self.lap0, self.spacing_m)
        else:
            lap = space_potential_particles(s.pos_m, deficient, nlist.ptr, nlist.idx, self.code,
                                            self.re_lap_m, self.lap0)
        return SpacePotential(laplacian.scale * lap, deficient)

    def deficient_source(self, s, role, nlist, dt_s: float, scheme_source: np.ndarray,
                         deficient: np.ndarray) -> np.ndarray:
        """The PPE source of the `deficient` particles (SpacePotential.deficient; class
        docstring), per particle: scheme_source (the scheme's own) blended with the space
        potential source by n*/n0 over mps.space_potential_blend; the rows of the other
        particles are not meaningful (their divergence is not computed)."""
        if self.divergence_source:
            div = divergence_vector(s.pos_m, s.vel_m_s, nlist.near.ptr, nlist.near.idx, self.re_nd_m, self.n0, role,
                                    self.corrected_divergence, deficient)
            spp = -np.clip(div, -self.divergence_limit_1_s, self.divergence_limit_1_s) / dt_s
        else:
            spp = np.zeros(s.count)
        lo, hi = self.blend
        ratio = s.number_density / self.n0
        chi = np.clip((ratio - lo) / (hi - lo), 0.0, 1.0) if hi > lo else (ratio >= hi).astype(float)
        return chi * scheme_source + (1.0 - chi) * spp


# -- source -----------------------------------------------------------------------
class DensitySource:
    """b_i = gamma (n*_i - n0) / (n0 w dt^2) (Koshizuka & Oka 1996; the reference code's
    relaxed form, gamma = mps.pressure_relaxation); w = Model.position_weight, the share of
    dt^2 grad p / rho the correction moves a particle by (1, or 1/2 under the verlet
    integrator), so that the step removes the share gamma of the density error either way."""

    reads = ("pressure_relaxation",)

    def __init__(self, n0: float, relaxation: float, position_weight: float = 1.0):
        self.n0 = n0
        self.relaxation = relaxation
        self.position_weight = position_weight

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model.n0_nd, case.mps.pressure_relaxation, model.position_weight)

    def rhs(self, s, role, nlist, dt_s: float) -> np.ndarray:
        return self.relaxation * (s.number_density - self.n0) / (self.n0 * self.position_weight * dt_s ** 2)


class MixedSource(DensitySource):
    """b_i = gamma (n*_i - n0) / (n0 dt^2) - <div u*>_i / dt (Tanaka & Masunaga 2010,
    J. Comput. Phys. 229: 4279); <div u*> the plain MPS model or, with
    mps.divergence_model = "corrected", the corrective matrix's (exact for a linear
    velocity field on any arrangement; kernels/operators.divergence_vector)."""

    reads = ("pressure_relaxation", "divergence_model")

    def __init__(self, n0: float, relaxation: float, re_m: float, corrected_divergence: bool = False,
                 position_weight: float = 1.0):
        super().__init__(n0, relaxation, position_weight)
        self.re_m = re_m
        self.corrected_divergence = corrected_divergence

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model.n0_nd, case.mps.pressure_relaxation, model.re_nd_m, case.mps.divergence_model == "corrected",
                   model.position_weight)

    def rhs(self, s, role, nlist, dt_s: float) -> np.ndarray:
        div = divergence_vector(s.pos_m, s.vel_m_s, nlist.near.ptr, nlist.near.idx, self.re_m, self.n0, role,
                                self.corrected_divergence)
        return super().rhs(s, role, nlist, dt_s) - div / dt_s


class HigherOrderSource:
    """b_i = (Dn/Dt)_i / (n0 dt), the higher-order source of Khayyer & Gotoh (2009, Coastal
    Eng. 56: 419): the exact rate of change of n from the predicted velocities u* at r*
    (kernels/operators.py: number_density_rate), in place of the displacement-based
    (n* - n0) / dt^2, so there is no 1/dt^2 amplification of a number-density error."""

    reads = ()

    def __init__(self, n0: float, re_m: float):
        self.n0 = n0
        self.re_m = re_m

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model.n0_nd, model.re_nd_m)

    def rate(self, s, role, nlist) -> np.ndarray:
        return number_density_rate(s.pos_m, s.vel_m_s, nlist.near.ptr, nlist.near.idx, self.re_m, role)

    def rhs(self, s, role, nlist, dt_s: float) -> np.ndarray:
        return self.rate(s, role, nlist) / (self.n0 * dt_s)


class ErrorCompensatingSource(HigherOrderSource):
    """b_i = [Dn/Dt + |eps_i| Dn/Dt + |Dn/Dt| eps_i] / (n0 dt), eps_i = (n*_i - n0) / n0:
    the higher-order source plus the error-compensating terms of Khayyer & Gotoh (2011,
    J. Comput. Phys. 230: 3093). The added terms are 2 eps Dn/Dt when the density error
    grows (eps and Dn/Dt of one sign) and vanish when it shrinks: a relaxation of the
    density error whose coefficient is the relative change of n in one step."""

    def rhs(self, s, role, nlist, dt_s: float) -> np.ndarray:
        rate = self.rate(s, role, nlist)
        eps = (s.number_density - self.n0) / self.n0
        return (rate + np.abs(eps) * rate + np.abs(rate) * eps) / (self.n0 * dt_s)


# -- laplacian (the PPE operator) ------------------------------------------------------
class StandardLaplacian:
    """a_ij = 2D / (lambda n0) w(r_ij) at re_lap (seed eq. 3), with the compressibility
    kappa = mps.compressibility_1_Pa on the diagonal, dummies extrapolated
    hydrostatically or left out (mps.wall_pressure), negative pressure clamped or kept
    (mps.negative_pressure)."""

    reads = ("compressibility_1_Pa", "wall_pressure", "negative_pressure")

    code = LAPLACIAN_STANDARD

    def __init__(self, model: Model, compressibility_1_Pa: float, hydrostatic: bool, clamp: bool):
        self.re_m = model.re_lap_m
        self.scale = 4.0 / (model.lambda_lap_m2 * model.n0_lap)
        self.compressibility_1_Pa = compressibility_1_Pa
        self.hydrostatic = hydrostatic
        self.clamp_negative = clamp

    @classmethod
    def from_case(cls, case, model: Model):
        m = case.mps
        return cls(model, m.compressibility_1_Pa, m.wall_pressure == "hydrostatic",
                   m.negative_pressure == "clamp")


class HigherOrderLaplacian(StandardLaplacian):
    """a_ij = 3 re / (n0 r_ij^3) at re_lap (2D), the higher-order Laplacian of Khayyer &
    Gotoh (2010, Appl. Ocean Res. 32: 124), from the divergence of the kernel's gradient
    instead of the lambda model; other options as the standard Laplacian."""

    code = LAPLACIAN_HIGHER_ORDER

    def __init__(self, model: Model, compressibility_1_Pa: float, hydrostatic: bool, clamp: bool):
        super().__init__(model, compressibility_1_Pa, hydrostatic, clamp)
        self.scale = 3.0 / model.n0_lap


# -- gradient -----------------------------------------------------------------------
class MinPressureGradient:
    """<grad p>_i = D/n0 sum_j (p_j - p^_i) r_ij w_ij / r^2 with p^_i the neighbourhood
    minimum (Koshizuka & Oka 1996; always repulsive), at re_nd; with
    mps.gradient_correction = "matrix" the corrective matrix replaces D/n0
    (Khayyer & Gotoh 2011; kernels/operators.py)."""

    reads = ("gradient_correction",)

    def __init__(self, model: Model, corrected: bool):
        self.re_m = model.re_nd_m
        self.n0 = model.n0_nd
        self.corrected = corrected

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model, case.mps.gradient_correction == "matrix")

    def gradient(self, s, role, nlist, virtual: SpacePotential | None = None) -> np.ndarray:
        """The pressure gradient of every particle; virtual: the step's space potential
        particles (None: none), whose p = 0 counts in the neighbourhood minimum p^_i. The
        minimum is found in the gradient's own pass (kernels/operators.gradient_from_minimum)."""
        zero_floor = np.zeros(0, bool) if virtual is None else virtual.deficient
        return gradient_from_minimum(s.pos_m, s.pressure_Pa, nlist.near.ptr, nlist.near.idx, self.re_m, self.n0,
                                     role, self.corrected, zero_floor)


class DifferenceGradient(MinPressureGradient):
    """<grad p>_i = D/n0 sum_j (p_j - p_i) r_ij w_ij / r^2 (the plain difference form)."""

    def reference(self, s, role, nlist, virtual: SpacePotential | None) -> np.ndarray:
        return s.pressure_Pa

    def gradient(self, s, role, nlist, virtual: SpacePotential | None = None) -> np.ndarray:
        """The pressure gradient of every particle with the reference of `reference`."""
        return gradient_scalar(s.pos_m, s.pressure_Pa, self.reference(s, role, nlist, virtual),
                               nlist.near.ptr, nlist.near.idx, self.re_m, self.n0, role, self.corrected)


class AntisymmetricGradient(DifferenceGradient):
    """<grad p>_i = D/n0 sum_j (p_i + p_j) r_ij w_ij / r^2 (Oochi, Koshizuka & Sakai 2010;
    the antisymmetry of CMPS, Khayyer & Gotoh 2008, Coastal Eng. J. 50: 179): the plain
    kernel with reference -p_i, since p_j - (-p_i) = p_i + p_j exactly. The pair term is
    symmetric in p, so pair forces are equal and opposite and the fluid and the floating
    bodies exchange exactly opposite pressure forces; no corrective matrix (it would
    break that). On the ideal lattice the p_i part sums to zero and the model is exact
    for a linear field; with p >= 0 every pair pushes apart. Off the lattice the p_i part
    is a stiffness in proportion to the pressure, which makes a standing wave 18 % too
    fast (docs/validation.md, "Sloshing": taken off with a hydrostatic background, the
    period comes right and the wave dies in three periods).

    CMPS as our sources write it also subtracts (p^_i + p^_j), the neighbourhood minima.
    For a smooth field p - p^ is nearly constant, so that term cancels the gradient
    (tests/test_operators.py: 0 instead of rho g on a hydrostatic lattice); it is left
    out here."""

    reads = ()

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model, False)

    def reference(self, s, role, nlist, virtual: SpacePotential | None) -> np.ndarray:
        return -s.pressure_Pa   # no SPP term (SpacePotentialSurface)


def split_head_m(case) -> float:
    """The split gradient's cap as a water head (m): mps.split_head_d particle spacings
    where the case gives it (mps.split_head_m is then None), else mps.split_head_m."""
    if case.mps.split_head_d is not None:
        return case.mps.split_head_d * case.particles.spacing_m
    return case.mps.split_head_m


class SplitGradient:
    """The antisymmetric form up to a cap, the corrected difference form above it
    (kernels/operators.gradient_split): <grad p>_i = D/n0 sum_j (q_i + q_j) r_ij w_ij / r^2
    + C_i sum_j (e_j - e_i) r_ij w_ij / r^2 with q = min(p, P), e = p - q, and the cap
    P = rho g h_split, h_split = split_head_m(case) (a water head). The antisymmetric form's
    p_i part is a stiffness in proportion to the pressure that makes a standing wave 18 %
    too fast (AntisymmetricGradient); capped, it is that of the water within h_split of the
    surface, and the deeper pressure's gradient comes from the consistent difference form
    (the corrective matrix of Khayyer & Gotoh 2011, for fluid rows only). Pair forces are
    exactly opposite, between the fluid and the floating bodies too, where both pressures
    are below the cap (a floe whose draft is less than h_split); the excess part is not a
    pair force. docs/validation.md, "Sloshing", has what it gains and costs.
    paired (mps.split_pair_matrix = "corrected"): the pair form normalised by the pair's
    mean corrective matrix (C_i + C_j)/2 in place of D/n0 (gradient_split_paired): still
    exactly antisymmetric, and exact for a linear q on a strained arrangement, where the
    plain form is off by the strain times grad q (the spurious elastic force that made a
    standing wave fast and damped it; docs/validation.md, "The pair form's matrix")."""

    reads = ("split_head_m", "split_head_d", "split_pair_matrix")

    def __init__(self, model: Model, cap_Pa: float, paired: bool = False):
        self.re_m = model.re_nd_m
        self.n0 = model.n0_nd
        self.cap_Pa = cap_Pa
        self.paired = paired

    @classmethod
    def from_case(cls, case, model: Model):
        return cls(model, case.fluid.density_kg_m3 * case.fluid.gravity_m_s2 * split_head_m(case),
                   case.mps.split_pair_matrix == "corrected")

    def gradient(self, s, role, nlist, virtual: SpacePotential | None = None) -> np.ndarray:
        """The pressure gradient of every particle (no space potential term, as
        AntisymmetricGradient)."""
        if self.paired:
            return gradient_split_paired(s.pos_m, s.pressure_Pa, self.cap_Pa, nlist.near.ptr, nlist.near.idx,
                                         self.re_m, self.n0, role, s.kind == FLUID)
        return gradient_split(s.pos_m, s.pressure_Pa, self.cap_Pa, nlist.near.ptr, nlist.near.idx, self.re_m,
                              self.n0, role, s.kind == FLUID)


# -- the registry: slot -> (case key in [mps], {name: stage}) ---------------------------
STAGES = {
    "filter": ("velocity_filter", {"off": NoFilter, "biharmonic": BiharmonicFilter}),
    "regulariser": ("collision", {"standard": Collision, "ds": DynamicStabilisation,
                                  "off": NoRegulariser}),
    "surface": ("surface", {"threshold": ThresholdSurface, "spp": SpacePotentialSurface}),
    "source": ("source_term", {"density": DensitySource, "mixed": MixedSource,
                               "hs": HigherOrderSource, "ecs": ErrorCompensatingSource}),
    "laplacian": ("laplacian", {"standard": StandardLaplacian, "hl": HigherOrderLaplacian}),
    "gradient": ("gradient", {"min_pressure": MinPressureGradient, "difference": DifferenceGradient,
                              "antisymmetric": AntisymmetricGradient, "split": SplitGradient}),
}


# -- presets: mps.scheme -> the stages it names (a stage named in the case overrides it) --
def stage_names(key: str) -> tuple[str, ...]:
    """The registered names of the stage chosen by case key mps.<key>."""
    for case_key, names in STAGES.values():
        if case_key == key:
            return tuple(names)
    raise KeyError(key)


def options_read(key: str, name: str, values) -> tuple[str, ...]:
    """The [mps] options that the stage `name` of case key mps.<key> reads in its
    from_case (its `reads`: a tuple, or a function of the case's [mps] values where what
    it reads depends on another option); values: the case's [mps] values by key."""
    for case_key, names in STAGES.values():
        if case_key == key:
            reads = names[name].reads
            return reads(values) if callable(reads) else reads
    raise KeyError(key)


@dataclass
class Scheme:
    """One composition of stages (module docstring)."""
    predictor: ExplicitPredictor
    filter: object
    regulariser: object
    surface: object
    source: object
    laplacian: object
    gradient: object

    @classmethod
    def from_case(cls, case, model: Model) -> "Scheme":
        chosen = {slot: names[getattr(case.mps, key)].from_case(case, model)
                  for slot, (key, names) in STAGES.items()}
        return cls(predictor=ExplicitPredictor.from_case(case, model), **chosen)

    def describe(self) -> dict[str, str]:
        """slot -> stage class name, for summary.json."""
        return {slot: type(getattr(self, slot)).__name__
                for slot in ("predictor", *STAGES)}
