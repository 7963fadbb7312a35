"""The presets of the MPS scheme's stages (`mps.scheme`): which stage and option each preset
names. Plain data, so that the case schema (config.schema) can fill a case's stages without
importing the scheme (scheme.py), which builds the stages from them.
"""

PRESETS = {
    "standard": {"collision": "standard", "surface": "threshold", "source_term": "density",
                 "laplacian": "standard", "gradient": "min_pressure"},
    # the combination that validates best (docs/validation.md, "The refined preset"): DS in
    # place of collisions; the split gradient, antisymmetric up to 2 cm of head (it
    # conserves momentum between fluid and floes; its pressure-proportional stiffness,
    # which at a 4 cm cap held a body of specific gravity 1.2 up and made waves fast, is
    # that of the top 2 cm; at 1.5 cm the dam-break front ran further ahead than the
    # standard scheme's at one point); the mixed source (Tanaka & Masunaga 2010) with a
    # density relaxation of 0.03 (0.01 let the bed pressure wander 2.05 %), which keeps the water
    # quiet where the density source needed the 4 cm cap's stiffness; the space potential
    # surface (no flickering flag) with the pressure extrapolated to the surface and the
    # velocity-divergence source at its deficient particles, held at 3 /s (at 10 /s a wall
    # jet's deficient particles fed the dam break's energy 0.13-0.78 %, a round-off
    # lottery) and blended to the scheme's source from n*/n0 = 0.95 to 0.99, so that
    # expanded water is pulled back. With the hexagonal start (particles.arrangement =
    # "auto" under this gradient) it meets the six still-water targets of issue 12 over
    # 4-5 s; the wave cases start on the square lattice, since the hexagonal one damps a
    # passing wave under these stages. The HS/ECS sources and HL moved the pressure
    # profile off (+10 % at the bed, -27 % near the top) and are not in it.
    "refined": {"collision": "ds", "surface": "spp", "source_term": "mixed", "pressure_relaxation": 0.03,
                "laplacian": "standard", "gradient": "split", "split_head_m": 0.02,
                "space_potential_source": "divergence", "space_potential_pressure": "extrapolated",
                "space_potential_divergence_limit_1_s": 3.0, "space_potential_blend": (0.95, 0.99)},
}
# the seed's wave cases and the flume: the refined stages with the split gradient's pair form
# normalised by the pair's mean corrective matrix and its cap at two spacings, which keep a
# wave undamped where the plain form's strain force damped it (the sloshing mode's decay
# 0.28 -> 0.060 /s), at the price of louder still water (0.0095 m/s rms from the square
# start; docs/validation.md, "The pair form's matrix" and "The wave cases' cap"). Its cases
# start on the square lattice (`particles.arrangement = "square"`).
PRESETS["waves"] = {**PRESETS["refined"], "split_pair_matrix": "corrected", "split_head_d": 2.0}
# one setting for still water and waves (issue 41; docs/validation.md, "The velocity filter"):
# the wave cases' stages from the hexagonal start (particles.arrangement "auto"), with the
# verlet step (time.integrator "auto"), which keeps a wave undamped, the corrected divergence,
# which keeps a short wave's strain from reading as a divergence at the surface rows, and the
# biharmonic velocity filter at 450 /s, which takes out the particle-scale jitter both make:
# at d = 1 cm the tank at rest 0.0030 m/s rms, 0.017 m/s at most, the floe within 0.85
# degrees, the sloshing mode decaying at 0.022 /s (0.30 under "refined"); the filter's
# one-sided operator at the surface raises its solitary wave by 12-16 %, so no case takes it yet
PRESETS["free_surface"] = {**PRESETS["waves"], "divergence_model": "corrected", "velocity_filter": "biharmonic",
                           "velocity_filter_rate_1_s": 450.0}
