"""Case files: validation messages, overrides, and the CLI's exit status."""
import subprocess
import sys

import pytest

from mpsfloe.config import CaseError, builtin_cases, load_case, validate_case
import tomllib


def _dam_break_dict():
    return tomllib.loads(builtin_cases()["dam_break"].read_text())


@pytest.mark.parametrize("name", sorted(builtin_cases()))
def test_builtin_cases_validate(name):
    case, _ = load_case(name)
    assert case.case.name == name


def _error(data):
    with pytest.raises(CaseError) as exc:
        validate_case(data, "bad.toml")
    return str(exc.value)


def test_unknown_key_is_named():
    data = _dam_break_dict()
    data["particles"]["spacing_mm"] = 3
    msg = _error(data)
    assert "bad.toml" in msg and "particles.spacing_mm" in msg and "unknown key" in msg


def test_negative_spacing_is_named():
    data = _dam_break_dict()
    data["particles"]["spacing_m"] = -0.01
    msg = _error(data)
    assert "particles.spacing_m" in msg and "greater than 0" in msg


def test_missing_section_is_named():
    data = _dam_break_dict()
    del data["time"]
    assert "'time' section is missing" in _error(data)


@pytest.mark.parametrize("path, value, fragment", [
    (("mps", "surface_threshold"), 1.2, "mps.surface_threshold"),
    (("mps", "radius_laplacian_d"), 0.9, "mps.radius_laplacian_d"),
    (("fluid", "density_kg_m3"), 0.0, "fluid.density_kg_m3"),
    (("time", "end_time_s"), -1.0, "time.end_time_s"),
    (("mps", "gradient"), "fancy", "mps.gradient"),
    (("mps", "space_potential_source"), "density", "mps.space_potential_source"),
    (("particles", "arrangement"), "triangular", "particles.arrangement"),
    (("mps", "space_potential_blend"), [0.99, 0.95], "mps.space_potential_blend"),
    (("mps", "space_potential_blend"), [0.3, 0.99], "mps.space_potential_blend"),
    (("mps", "space_potential_divergence_limit_1_s"), 0.0, "mps.space_potential_divergence_limit_1_s"),
])
def test_ranges_checked(path, value, fragment):
    data = _dam_break_dict()
    data[path[0]][path[1]] = value
    assert fragment in _error(data)


def test_region_outside_domain():
    data = _dam_break_dict()
    data["fluid_regions"][0]["x_max_m"] = 5.0
    assert "outside the domain" in _error(data)


def test_override_sets_nested_and_list_keys():
    case, _ = load_case("dam_break", ["particles.spacing_m=0.02", "fluid_regions.0.x_max_m=0.3"])
    assert case.particles.spacing_m == 0.02
    assert case.fluid_regions[0].x_max_m == 0.3


def test_overlapping_solids_are_reported():
    from mpsfloe.geometry import build_geometry
    case, _ = load_case("dam_break", ['solids=[{type="tank",x_min_m=0.0,x_max_m=1.0,y_min_m=0.0,y_max_m=0.6},'
                                      '{type="rectangle",name="block",x_min_m=-0.02,x_max_m=0.1,y_min_m=-0.02,y_max_m=0.05}]'])
    geo = build_geometry(case)
    assert any("block" in w and "overlaps" in w for w in geo.warnings)


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "mpsfloe", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("edit, key", [
    ("[particles]\nspacing_m = 0.01\nbogus = 1\n", "particles.bogus"),
    ("[particles]\nspacing_m = -0.01\n", "particles.spacing_m"),
    ("", "particles"),
])
def test_cli_bad_case_exit_2_one_line(tmp_path, edit, key):
    text = builtin_cases()["dam_break"].read_text()
    start = text.index("[particles]")
    end = text.index("[fluid]")
    bad = tmp_path / "bad.toml"
    bad.write_text(text[:start] + edit + text[end:])
    r = _cli("run", str(bad), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and key in lines[0] and "Traceback" not in r.stderr


def test_cli_unreadable_toml(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[case\nname = ")
    r = _cli("check", str(bad))
    assert r.returncode == 2 and "not valid TOML" in r.stderr and "Traceback" not in r.stderr


def test_cli_lists_cases():
    r = _cli("cases")
    assert r.returncode == 0 and "dam_break" in r.stdout and "hydrostatic" in r.stdout


def test_scheme_preset_names_its_stages_and_a_named_stage_overrides_it():
    from mpsfloe.config.presets import PRESETS
    case, _ = load_case("hydrostatic", ['mps.scheme="refined"'])
    for key, name in PRESETS["refined"].items():
        assert getattr(case.mps, key) == name
    case, _ = load_case("hydrostatic", ['mps.scheme="refined"', 'mps.collision="standard"'])
    assert case.mps.collision == "standard" and case.mps.source_term == PRESETS["refined"]["source_term"]
    default = load_case("hydrostatic")[0].mps                               # refined by default
    assert default.scheme == "refined" and default.source_term == PRESETS["refined"]["source_term"]
    standard = load_case("hydrostatic", ['mps.scheme="standard"'])[0].mps
    assert (standard.source_term, standard.pressure_relaxation, standard.split_head_m) == ("density", 0.2, 0.04)
    data = _dam_break_dict()
    data["mps"]["scheme"] = "fancy"
    assert "mps.scheme" in _error(data)


def test_a_run_written_before_an_option_existed_has_the_same_setup():
    """run_setup: a run's case.json as this version reads it. A run written before
    solver.initial_guess and [[damping_zones]] existed (so without them) has the setup of
    the same case today, so `run --continue` and an ensemble rerun go on with it; a changed
    value differs, the end time does not count, and a case.json this version cannot read
    gives None."""
    import copy
    from mpsfloe.config import run_setup
    case, _ = load_case("channel_current")
    today = case.model_dump(mode="json")
    old = copy.deepcopy(today)
    del old["solver"]["initial_guess"]
    del old["damping_zones"]
    old["time"]["end_time_s"] = 3.0
    assert run_setup(old) == run_setup(today)
    old["mps"]["ds_distance_d"] = 0.7
    assert run_setup(old) is not None and run_setup(old) != run_setup(today)
    old["mps"]["no_such_key"] = 1
    assert run_setup(old) is None


def test_validate_offers_every_validation():
    from mpsfloe.cli import _parser
    from mpsfloe.validation import VALIDATIONS
    sub = next(a for a in _parser()._actions if a.dest == "command")
    only = next(a for a in sub.choices["validate"]._actions if a.dest == "only")
    assert list(only.choices) == list(VALIDATIONS)


@pytest.mark.parametrize("override, words", [
    ("mps.split_head_m=0.0", ["mps.split_head_m", "greater than 0"]),
    ("mps.split_head_d=-1.0", ["mps.split_head_d", "greater than 0"]),
    ('mps.gradient="spilt"', ["mps.gradient", "'split'"]),
    ('mps.split_pair_matrix="matrix"', ["mps.split_pair_matrix", "'corrected'"]),
])
def test_bad_gradient_keys_name_the_key(override, words):
    with pytest.raises(CaseError) as err:
        load_case("dam_break", [override])
    assert all(w in str(err.value) for w in words)


def test_split_head_in_spacings_scales_with_the_spacing():
    """mps.split_head_d gives the split gradient's cap in particle spacings (the wave
    cases' 1.0): rho g h with h = split_head_d d at any d, in place of split_head_m; both
    given is refused with both names."""
    from mpsfloe.config import run_setup
    from mpsfloe.model import Model
    from mpsfloe.scheme import SplitGradient, split_head_m
    for d in (0.01, 0.02):
        case = load_case("dam_break", ["mps.split_head_d=1.5", f"particles.spacing_m={d}"])[0]
        assert split_head_m(case) == pytest.approx(1.5 * d, rel=1e-12)
        assert SplitGradient.from_case(case, Model.from_case(case)).cap_Pa == pytest.approx(1000 * 9.81 * 1.5 * d)
        assert run_setup(case.model_dump(mode="json")) is not None                    # its case.json reads back
    assert split_head_m(load_case("dam_break")[0]) == 0.02                       # the preset's, in metres
    with pytest.raises(CaseError) as err:
        load_case("dam_break", ["mps.split_head_m=0.02", "mps.split_head_d=1.0"])
    assert "mps.split_head_m" in str(err.value) and "mps.split_head_d" in str(err.value)


def test_the_pair_matrix_option_chooses_the_split_gradients_kernel():
    """mps.split_pair_matrix: "corrected" gives the split gradient the pair's mean corrective
    matrix (the paired kernel), "plain" the antisymmetric form's 2/n0; the sloshing
    validation's "wave cases' gradient" is the stages the wave_flume runs."""
    from mpsfloe.model import Model
    from mpsfloe.scheme import SplitGradient
    for matrix, paired in (("corrected", True), ("plain", False)):
        case = load_case("wave_flume", [f'mps.split_pair_matrix="{matrix}"'])[0]
        assert SplitGradient.from_case(case, Model.from_case(case)).paired == paired
    from mpsfloe.validation import WAVE_CASES_GRADIENT
    keys = ("scheme", "split_pair_matrix", "split_head_d", "split_head_m", "gradient")
    slosh, flume = load_case("sloshing", WAVE_CASES_GRADIENT)[0], load_case("wave_flume")[0]
    assert [getattr(slosh.mps, k) for k in keys] == [getattr(flume.mps, k) for k in keys]
    assert slosh.particles.arrangement == flume.particles.arrangement


def test_the_verlet_integrator_halves_the_corrections_displacement():
    """time.integrator = "verlet" halves the correction's displacement, so the density source
    is divided by the position weight 1/2 (Model.position_weight); "euler" keeps 1; another
    name is refused."""
    from mpsfloe.model import Model
    from mpsfloe.scheme import MixedSource
    for integrator, weight in (("euler", 1.0), ("verlet", 0.5)):
        case = load_case("wave_flume", [f'time.integrator="{integrator}"'])[0]
        model = Model.from_case(case)
        assert model.half_drift == (integrator == "verlet") and model.position_weight == weight
        assert MixedSource.from_case(case, model).position_weight == weight
    with pytest.raises(CaseError, match="time.integrator"):
        load_case("wave_flume", ['time.integrator="rk4"'])


def test_second_order_theory_is_named_and_checked():
    """wavemaker.second_order_theory: "full" by default, "long_wave" by name, anything
    else named in the message."""
    assert load_case("wave_flume")[0].wavemaker.second_order_theory == "full"
    assert load_case("wave_flume", ['wavemaker.second_order_theory="long_wave"'])[0].wavemaker.second_order_theory == "long_wave"
    with pytest.raises(CaseError) as err:
        load_case("wave_flume", ['wavemaker.second_order_theory="schaffer"'])
    assert "wavemaker.second_order_theory" in str(err.value)


def test_every_problem_of_a_case_file_is_listed(tmp_path):
    """A case file with three problems gets one message listing all three, each naming its key
    (an unknown key as unknown), not the first alone."""
    bad = tmp_path / "bad.toml"
    bad.write_text('[case]\nname = "bad"\n[domain]\nx_min_m = 0.0\nx_max_m = 1.0\ny_min_m = 0.0\ny_max_m = 1.0\n'
                   '[particles]\nspacing_m = -0.01\ncolour = "red"\n[time]\nend_time_s = 1.0\n'
                   '[[fluid_regions]]\ntype = "rectangle"\nx_min_m = 0.0\nx_max_m = 0.5\ny_min_m = 0.0\ny_max_m = "0.3"\n')
    with pytest.raises(CaseError) as err:
        load_case(str(bad))
    text = str(err.value)
    assert "has 3 problems" in text and "'particles.spacing_m'" in text
    assert "unknown key 'particles.colour'" in text and "'fluid_regions.0.y_max_m'" in text


def test_no_import_cycles_between_the_modules():
    """The package's modules import one another without a cycle, lazy imports inside
    functions included (those under TYPE_CHECKING are only for annotations): the case schema
    does not import the scheme, the simulation not the wave-target calibration."""
    import ast
    from pathlib import Path
    root = Path(__file__).resolve().parents[1] / "src" / "mpsfloe"
    graph = {}
    for path in root.rglob("*.py"):
        name = "mpsfloe." + ".".join(path.relative_to(root).with_suffix("").parts)
        name = name.removesuffix(".__init__")
        deps = set()
        tree = ast.parse(path.read_text())
        typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                       and getattr(block.test, "id", "") == "TYPE_CHECKING" for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mpsfloe"):
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("mpsfloe")}
        graph[name] = {d for d in deps if d in graph or (root / Path(*d.split(".")[1:])).with_suffix(".py").exists()
                       or (root / Path(*d.split(".")[1:]) / "__init__.py").exists()}
    state = {}

    def visit(node, stack):
        state[node] = "open"
        for dep in graph.get(node, ()):
            if dep == node or dep.startswith(node + "."):
                continue   # a package importing its own submodules
            if state.get(dep) == "open":
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(dep):] + [dep]))
            if dep not in state:
                visit(dep, stack + [dep])
        state[node] = "done"
    for module in sorted(graph):
        if module not in state:
            visit(module, [module])


def test_import_mpsfloe_sets_nothing_process_wide():
    """`import mpsfloe` (a notebook's) sets no environment variable and loads no numpy; the
    command sets what a run wants before numpy loads (process.py)."""
    code = ("import os, sys; before = dict(os.environ); import mpsfloe; "
            "assert dict(os.environ) == before, 'environment changed'; "
            "assert 'numpy' not in sys.modules, 'numpy loaded'; print(mpsfloe.__version__)")
    env = {k: v for k, v in __import__("os").environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "GOMP_SPINCOUNT")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    code = ("import os; import mpsfloe.command; print(os.environ['GOMP_SPINCOUNT'], os.environ['OPENBLAS_NUM_THREADS'])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.stdout.split() == ["30000", "1"], r.stderr


def test_the_waves_preset_is_the_refined_one_with_the_corrected_pair_form():
    """mps.scheme = "waves" (the wave cases' preset): every option of "refined" but the split
    gradient's pair matrix ("corrected") and its cap (two spacings, in place of 2 cm); a cap
    the case gives in either unit replaces the preset's, and the five wave cases name it."""
    refined, waves = load_case("hydrostatic")[0].mps, load_case("hydrostatic", ['mps.scheme="waves"'])[0].mps
    differ = {k for k in type(refined).model_fields if getattr(refined, k) != getattr(waves, k)}
    assert differ == {"scheme", "split_pair_matrix", "split_head_d", "split_head_m"}
    assert (waves.split_pair_matrix, waves.split_head_d, waves.split_head_m) == ("corrected", 2.0, None)
    own = load_case("hydrostatic", ['mps.scheme="waves"', "mps.split_head_m=0.01"])[0].mps
    assert (own.split_head_m, own.split_head_d) == (0.01, None)
    for name in ("tank_spilling", "tank_plunging", "solitary_wave", "wave_flume", "pier_driftwood"):
        assert load_case(name)[0].mps.scheme == "waves", name


class _Recording:
    """A case's [mps] values that note which of them are read."""

    def __init__(self, mps):
        self._mps, self.read = mps, set()

    def __getattr__(self, key):
        self.read.add(key)
        return getattr(self._mps, key)


@pytest.mark.parametrize("overrides", [[], ['mps.space_potential_source="zero"'], ['mps.scheme="standard"']])
def test_every_stage_declares_the_options_it_reads(overrides):
    """A stage's `reads` (scheme.options_read) is what its from_case reads of [mps], beyond
    the stage names and the radii: the refusal of unread options rests on it."""
    from types import SimpleNamespace
    from mpsfloe.config.schema import STAGE_KEYS
    from mpsfloe.model import Model
    from mpsfloe.scheme import STAGES, options_read
    case = load_case("dam_break", overrides)[0]
    model = Model.from_case(case)
    values = case.mps.model_dump()
    for key, names in STAGES.values():
        for name, stage in names.items():
            mps = _Recording(case.mps)
            parts = {k: getattr(case, k) for k in type(case).model_fields} | {"mps": mps}
            stage.from_case(SimpleNamespace(**parts), model)
            read = mps.read - {*STAGE_KEYS, "scheme", "radius_number_density_d", "radius_laplacian_d"}
            assert read == set(options_read(key, name, values)), (key, name)


@pytest.mark.parametrize("overrides, option, stage", [
    (["mps.restitution=0.5"], "restitution", "collision = 'standard'"),
    (['mps.scheme="standard"', "mps.split_head_m=0.03"], "split_head_m", "gradient = 'split'"),
    (['mps.scheme="standard"', "mps.ds_distance_d=0.7"], "ds_distance_d", "collision = 'ds'"),
    (["mps.surface_threshold=0.95"], "surface_threshold", "surface = 'threshold'"),
    (['mps.gradient_correction="matrix"'], "gradient_correction", "gradient = 'min_pressure'"),
    (['mps.source_term="density"', 'mps.space_potential_source="zero"', 'mps.divergence_model="corrected"'],
     "divergence_model", "source_term = 'mixed'"),
])
def test_an_option_no_chosen_stage_reads_is_refused_with_the_stage_named(overrides, option, stage):
    with pytest.raises(CaseError) as err:
        load_case("dam_break", overrides)
    assert option in str(err.value) and stage in str(err.value) and "do not read it" in str(err.value)


def test_options_at_their_preset_or_default_value_and_read_ones_are_accepted():
    """An option at its preset's or default value changes nothing and is accepted (every
    run's case.json holds all of them), as is one a chosen stage reads."""
    for overrides in (["mps.restitution=0.2"], ['mps.scheme="standard"', "mps.split_head_m=0.04"],
                      ['mps.gradient="min_pressure"', 'mps.gradient_correction="matrix"'],
                      ['mps.scheme="standard"', "mps.restitution=0.5"],
                      ['mps.space_potential_source="zero"', 'mps.divergence_model="corrected"']):
        load_case("dam_break", overrides)
    for name, overrides in [*((n, []) for n in builtin_cases()), ("dam_break", ['mps.gradient="min_pressure"']),
                            ("dam_break", ['mps.scheme="standard"']),
                            ("hydrostatic", ['mps.scheme="waves"', 'mps.gradient="min_pressure"'])]:
        case = load_case(name, overrides)[0]
        assert validate_case(case.model_dump(mode="json"), "case.json") == case, (name, overrides)
