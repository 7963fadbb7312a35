"""Case validation under fuzzing: every malformed case file gives exit status 2 and one
line naming the problem, never a traceback (hypothesis generates the cases)."""
import copy
import json
import math
import tomllib

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mpsfloe.cli import main
from mpsfloe.config import builtin_cases

BASE = tomllib.loads(builtin_cases()["floe_at_rest"].read_text())
BASE["particles"]["spacing_m"] = 0.02


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(data: dict) -> str:
    """A small TOML writer for case dicts: tables, arrays of tables, values."""
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {toml_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for item in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{kk} = {toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


REQUIRED = [("case",), ("domain",), ("particles",), ("time",), ("fluid_regions",),
            ("case", "name"), ("domain", "x_min_m"), ("domain", "y_max_m"), ("particles", "spacing_m"),
            ("time", "end_time_s"), ("fluid_regions", 0, "type"), ("fluid_regions", 0, "x_max_m"),
            ("solids", 0, "type"), ("bodies", 0, "length_m"), ("bodies", 0, "specific_gravity")]
NUMERIC = [("domain", "x_max_m"), ("particles", "spacing_m"), ("time", "end_time_s"),
           ("time", "courant"), ("fluid", "density_kg_m3"), ("fluid_regions", 0, "y_max_m"),
           ("bodies", 0, "thickness_m"), ("bodies", 0, "specific_gravity"), ("output", "interval_s")]
# (path, value) pairs that are out of range for the schema
ABSURD = [(("particles", "spacing_m"), v) for v in (0.0, -0.01, 1e-7, 5.0, math.nan, math.inf)] + [
    (("time", "end_time_s"), v) for v in (0.0, -1.0, math.nan)] + [
    (("time", "courant"), v) for v in (0.0, 1.5, -0.2)] + [
    (("fluid", "density_kg_m3"), v) for v in (0.0, -1000.0)] + [
    (("fluid", "gravity_m_s2"), v) for v in (-9.81, 1e4)] + [
    (("mps", "surface_threshold"), v) for v in (0.0, 1.0, 2.0)] + [
    (("mps", "radius_laplacian_d"), v) for v in (0.5, 1.0, 100.0)] + [
    (("particles", "wall_rows"), v) for v in (0, -2, 50)] + [
    (("bodies", 0, "specific_gravity"), v) for v in (0.0, -0.9)] + [
    (("output", "body_interval_s"), 0.5), (("solver", "relative_tolerance"), 2.0),
    (("domain", "x_max_m"), -1.0), (("time", "max_dt_s"), 0.0), (("domain", "on_exit"), "explode"),
    (("mps", "collision"), "sometimes"), (("solver", "method"), "magic")]
WRONG_TYPES = st.sampled_from(["0.01", "", [0.01], {"a": 1}, True, [[1, 2]]])


def get_parent(data, path):
    """The table holding path[-1] (optional sections are created)."""
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {}) if isinstance(key, str) else node[key]
    return node


@st.composite
def malformed(draw):
    data = copy.deepcopy(BASE)
    kind = draw(st.sampled_from(["delete", "type", "unknown", "absurd", "overlap", "outside", "toml"]))
    if kind == "delete":
        path = draw(st.sampled_from(REQUIRED))
        parent = get_parent(data, path)
        del parent[path[-1]]
    elif kind == "type":
        path = draw(st.sampled_from(NUMERIC))
        get_parent(data, path)[path[-1]] = draw(WRONG_TYPES)
    elif kind == "unknown":
        section = draw(st.sampled_from(["case", "domain", "particles", "time", "mps", "fluid", None]))
        key = draw(st.from_regex(r"[a-z][a-z0-9_]{0,12}", fullmatch=True).filter(
            lambda k: k not in {"name", "description"}))
        key = f"zz_{key}"
        if section is None:
            data["fluid_regions"][0][key] = 1.0
        else:
            data.setdefault(section, {})[key] = 1.0
    elif kind == "absurd":
        path, value = draw(st.sampled_from(ABSURD))
        parent = get_parent(data, path)
        parent[path[-1]] = value
    elif kind == "overlap":
        body = copy.deepcopy(data["bodies"][0])
        dx = draw(st.floats(-0.03, 0.03))
        body["name"] = "twin"
        body["center_m"] = [body["center_m"][0] + dx, body["center_m"][1]]
        data["bodies"].append(body)
    elif kind == "outside":
        target = draw(st.sampled_from(["fluid", "solid", "body"]))
        shift = draw(st.floats(0.2, 50.0))
        if target == "fluid":
            data["fluid_regions"][0]["x_max_m"] = data["domain"]["x_max_m"] + shift
        elif target == "solid":
            data["solids"][0]["x_max_m"] = data["domain"]["x_max_m"] + shift
        else:
            data["bodies"][0]["center_m"] = [data["domain"]["x_max_m"] + shift, 0.1]
    if kind == "toml":
        junk = draw(st.sampled_from(["[[[", "x = ", "= 1", "[domain\nx=1", "a = [1, 2", "\x00\x01", "[a]\n[a]\n"]))
        return (to_toml(data) + junk).encode() if draw(st.booleans()) else b"\xff\xfe" + to_toml(data).encode()
    return to_toml(data).encode()


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=malformed())
def test_malformed_cases_exit_2_with_one_line(text, tmp_path, capsys):
    path = tmp_path / "case.toml"
    path.write_bytes(text)
    rc = main(["check", str(path)])
    err = capsys.readouterr().err.strip()
    assert rc == 2, (text, err)
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "error" in err


def test_the_base_case_is_valid(tmp_path, capsys):
    path = tmp_path / "case.toml"
    path.write_text(to_toml(BASE))
    assert main(["check", str(path)]) == 0
