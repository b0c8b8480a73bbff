"""Scene files (TOML / JSON): round trips, field-by-field errors, size limits, a fuzzer of
the reader, and the command line running a scene file."""

import copy
import dataclasses
import inspect
import json
import math
import random
import signal
import tomllib
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import sphnumba as s
from sphnumba.cli import main
from sphnumba.scene.file_checks import show
from sphnumba.scene.files import (
    Limits,
    RunSettings,
    SceneFeatureUnsupported,
    SceneFileError,
    dumps_scene,
    estimate_particles,
    load_scene_file,
    loads_scene,
    save_scene_file,
    scene_file_data,
)
from sphnumba.scene.toml_write import dumps_toml

ROOT = Path(__file__).resolve().parents[1]


def built_arrays(scene):
    b = scene.build()
    return dict(fluid_pos=b.fluid_pos, fluid_rho=b.fluid_rho, fluid_mass=b.fluid_mass,
                wall_pos=b.wall_pos, wall_vol=b.wall_vol, lo=b.lo, hi=b.hi,
                c0=np.array(b.c0))


def assert_same_build(a, b):
    x, y = built_arrays(a), built_arrays(b)
    for k in x:
        np.testing.assert_array_equal(x[k], y[k], err_msg=k)


# -- round trips ------------------------------------------------------------------------
# thesis-03 samples a 90 000-particle container: the other thesis scenes cover solids
ROUND_TRIP_CASES = [c for c in s.CASES if c != "thesis-03"]


@pytest.mark.parametrize("fmt", ["toml", "json"])
@pytest.mark.parametrize("case", ROUND_TRIP_CASES)
def test_every_case_round_trips_to_the_same_built_scene(case, fmt, tmp_path):
    scene = s.make_case(case)
    path = save_scene_file(tmp_path / f"case.{fmt}", scene, RunSettings(t_end=0.5))
    back = load_scene_file(path)
    assert back.scene == scene
    assert back.run == RunSettings(t_end=0.5)
    assert_same_build(scene, back.scene)


def test_cli_writes_a_case_that_loads_back_identically(tmp_path):
    path = tmp_path / "db.toml"
    assert main(["cases", "--write", "dam-break-2d", str(path), "--dx", "0.04"]) == 0
    back = load_scene_file(path)
    assert_same_build(s.make_case("dam-break-2d", dx=0.04), back.scene)
    assert back.output_path() == tmp_path / "dam-break-2d.h5"
    # never silently overwritten
    before = path.read_bytes()
    assert main(["cases", "--write", "hydrostatic-tank-2d", str(path)]) == 2
    assert path.read_bytes() == before


def test_scene_with_every_optional_field_round_trips(tmp_path):
    scene = s.Scene(dim=3, dx=0.1, h_factor=1.7, kernel="wendland_c2",
                    fluid=s.Fluid(rho0=997.0, nu=1e-6, alpha=0.1, wall_alpha=0.0, wall_nu=2e-6),
                    domain=((-1.0, -1.0, -1.0), (3.0, 2.0, 3.0)), gravity=(0.5, 0.0, -9.0),
                    c0=33.3, max_speed=3.1, outflow=True,
                    name='odd "name" \\ with\nnewline\t\x01 é')
    scene.add_tank(lo=(0, 0, 0), hi=(1, 1, 1), open=(), layers=2)
    scene.add_tank(lo=(1.5, 0, 0), hi=(1.9, 0.5, 1), open=("top", "x-"))
    scene.add_block(lo=(0, 0, 0), hi=(0.5, 1, 0.5), hydrostatic=False)
    run = RunSettings(t_end=2.5, solver="wcsph", backend="cuda", neighbours="linked_list",
                      dtype="float32", dt=1e-4, cfl=0.3, force_cfl=0.2, max_dt=5e-3,
                      density="shepard", skin=0.02, rebuild_every=4, reorder_every=0,
                      clamp_negative_pressure=False, lattice_normalise=False, compensated=True,
                      output="out/run.h5", output_every=0.05)
    for fmt in ("toml", "json"):
        back = load_scene_file(save_scene_file(tmp_path / f"all.{fmt}", scene, run))
        assert back.scene == scene and back.run == run
        assert back.output_path() == tmp_path / "out" / "run.h5"
        assert_same_build(scene, back.scene)


def test_run_settings_cover_every_simulation_keyword():
    sim_keywords = set(inspect.signature(s.Simulation.__init__).parameters) - {"self", "scene"}
    fields = {f.name for f in dataclasses.fields(RunSettings)}
    assert sim_keywords <= fields, f"scene files cannot set {sim_keywords - fields}"
    assert set(RunSettings(t_end=1.0).simulation_kwargs()) == sim_keywords


def test_particle_estimate_is_exact_for_fluid_and_bounds_walls():
    for case in ROUND_TRIP_CASES:
        scene = s.make_case(case)
        fluid, walls = estimate_particles(scene)
        b = scene.build()
        assert fluid == b.n_fluid and b.n_wall <= walls, case


def test_example_files_load_and_build():
    examples = sorted((ROOT / "examples").glob("*.toml"))
    assert examples
    for path in examples:
        sf = load_scene_file(path)
        assert sf.scene.build().n_fluid > 0


def test_readme_example_is_the_example_file():
    block = (ROOT / "README.md").read_text().split("```toml\n", 1)[1].split("```", 1)[0]
    readme = loads_scene(block)
    example = load_scene_file(ROOT / "examples" / "double_dam_break_2d.toml")
    assert readme.scene == example.scene and readme.run == example.run


# -- errors name the field, its value and what is allowed --------------------------------
def base_data():
    scene = s.make_case("dam-break-2d", dx=0.05)
    scene.add_tank(lo=(4.0, 0.0), hi=(5.0, 1.0))
    return scene_file_data(scene, RunSettings(t_end=0.1))


def toml_text(data):
    """TOML of ``data``, allowing nan / inf and huge ints (the writer refuses non-finite)."""
    marks = {}

    def mark(v):
        if isinstance(v, float) and not math.isfinite(v):
            marks[f"__M{len(marks)}__"] = "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
            return list(marks)[-1]
        if isinstance(v, dict):
            return {k: mark(x) for k, x in v.items() if x is not None}
        if isinstance(v, list):
            return [mark(x) for x in v if x is not None]
        return v

    text = dumps_toml(mark(data))
    for k, v in marks.items():
        text = text.replace(f'"{k}"', v)
    return text


def json_text(data):
    return json.dumps(data)


def setp(d, path, value):
    *head, last = path
    for k in head:
        d = d[k]
    if value is DELETE:
        del d[last]
    else:
        d[last] = value


DELETE = object()

ERRORS = [
    # (path in the data, new value, field named in the message, words of the rule)
    (("dxx",), 0.05, "dxx", "did you mean 'dx'"),
    (("tanks", 1, "hii"), [1.0, 2.0], "tanks[1].hii", "did you mean 'hi'"),
    (("run", "output", "evry"), 0.1, "run.output.evry", "did you mean 'every'"),
    (("fluid", "rho"), 1.0, "fluid.rho", "did you mean 'rho0'"),
    (("dx",), "0.05", "dx", "must be a finite number in (0, 1e+06] [m]"),
    (("dim",), 2.0, "dim", "must be the integer 2 or 3"),
    (("dim",), 4, "dim", "must be the integer 2 or 3"),
    (("blocks", 0, "hydrostatic"), 1, "blocks[0].hydrostatic", "true or false"),
    (("outflow",), "yes", "outflow", "true or false"),
    (("tanks", 0, "layers"), 2.5, "tanks[0].layers", "integer in [1, 10]"),
    (("tanks", 0, "open"), "top", "tanks[0].open", "list of sides"),
    (("tanks", 0, "open"), ["roof"], "tanks[0].open[0]", "must be one of"),
    (("blocks",), {"lo": [0, 0], "hi": [1, 1]}, "blocks", "array of tables"),
    (("fluid",), 3, "fluid", "must be a table"),
    (("dx",), -0.05, "dx", "in (0, 1e+06]"),
    (("dx",), 0, "dx", "in (0, 1e+06]"),
    (("fluid", "rho0"), 0.0, "fluid.rho0", "in (0, 1e+06] [kg/m^3]"),
    (("fluid", "nu"), -1e-6, "fluid.nu", "in [0, 1e+06]"),
    (("fluid", "alpha"), 1.5, "fluid.alpha", "in [0, 1]"),
    (("h_factor",), 2.5, "h_factor", "in [1, 2]"),
    (("dx",), math.nan, "dx", "finite"),
    (("gravity",), [0.0, math.inf], "gravity[1]", "finite"),
    (("c0",), -math.inf, "c0", "finite"),
    (("dx",), 10**400, "dx", "too large for a float"),
    (("blocks", 0, "hi"), [1e308, 1.0], "blocks[0].hi[0]", "in [-1e+06, 1e+06]"),
    (("blocks", 0, "lo"), [0.0, 0.0, 0.0], "blocks[0].lo", "has 3 components"),
    (("gravity",), [-9.81], "gravity", "has 1 components"),
    (("domain",), {"lo": [0, 0]}, "domain.hi", "is missing"),
    (("tanks", 1, "hi"), [4.0, 1.0], "tanks[1].hi", "must exceed lo"),
    (("blocks", 0, "hi"), [0.5, -1.0], "blocks[0].hi", "must exceed lo"),
    (("blocks", 0, "hi"), [0.01, 1.0], "blocks[0].hi", "thinner than dx"),
    (("kernel",), "gauss", "kernel", "must be one of"),
    (("run", "solver"), "wcsp", "run.solver", "did you mean 'wcsph'"),
    (("run", "backend"), "gpu", "run.backend", "must be one of 'cpu', 'cuda'"),
    (("run", "neighbours"), "grid", "run.neighbours", "must be one of"),
    (("run", "dtype"), "float16", "run.dtype", "must be one of"),
    (("run", "t_end"), DELETE, "run.t_end", "is missing"),
    (("run",), DELETE, "run", "is missing"),
    (("run", "t_end"), -1.0, "run.t_end", "> 0"),
    (("run", "cfl"), 2.0, "run.cfl", "in (0, 1]"),
    (("run", "rebuild_every"), 3, "run.rebuild_every", "run.skin > 0"),
    (("run", "reorder_every"), -1, "run.reorder_every", ">= 0"),
    (("run", "solver_options"), {"tolerance": 0.01}, "run.solver_options.tolerance",
     "takes: neighbour_list"),
    (("run", "output", "format"), "xdmf", "run.output.format", "'hdf5'"),
    (("run", "output", "every"), 0.0, "run.output.every", "> 0"),
    (("name",), "x" * 5000, "name", "at most 1000"),
    (("format",), "sphnumba-scene-9", "format", "sphnumba-scene-1"),
    (("dx",), 1e-9, "dx", "particles"),
]


@pytest.mark.parametrize("fmt", ["toml", "json"])
@pytest.mark.parametrize("path,value,field,rule", ERRORS, ids=[e[2] for e in ERRORS])
def test_each_bad_field_is_named_with_its_value(path, value, field, rule, fmt):
    data = base_data()
    setp(data, path, value)
    text = toml_text(data) if fmt == "toml" else json_text(data)
    with pytest.raises(SceneFileError) as e:
        loads_scene(text, fmt, source=f"bad.{fmt}")
    msg = str(e.value)
    assert isinstance(e.value, s.SceneError)
    assert msg.startswith(f"bad.{fmt}: ") and e.value.field == field, msg
    assert rule in msg, msg
    if value is DELETE or field.endswith("domain.hi"):
        assert f"{field} is missing" in msg
    else:
        shown = value[int(field.rsplit("[", 1)[1][:-1])] if field.endswith("]") else value
        last = field.rsplit(".", 1)[-1]
        if isinstance(value, dict) and last in value:
            shown = value[last]
        assert f"{field} = {show(shown)}" in msg, msg


def test_huge_integers_are_shown_briefly():
    with pytest.raises(SceneFileError) as e:
        loads_scene(toml_text({**base_data(), "dx": 10**400}))
    assert "<an integer of 401 digits>" in str(e.value) and len(str(e.value)) < 300


def test_json_duplicate_keys_and_overlapping_blocks_are_errors():
    text = json_text(base_data())
    with pytest.raises(SceneFileError, match="dx = .*given twice"):
        loads_scene(text.replace('"dx": 0.05', '"dx": 0.05, "dx": 0.1'), "json")
    data = base_data()
    data["blocks"][0]["lo"] = [-0.2, 0.0]
    with pytest.raises(SceneFileError, match=r"blocks\[0\].*overlaps the walls.*tanks\[0\]"):
        loads_scene(toml_text(data))


def test_a_top_level_key_below_a_table_gets_a_toml_hint():
    text = dumps_scene(s.make_case("dam-break-2d", dx=0.05)).replace("\n[run]\n",
                                                                      "\nc0 = 40.0\n[run]\n")
    with pytest.raises(SceneFileError, match=r"tanks\[0\].c0 = 40.0: unknown key .* go before "
                                             r"the first \[table\] header"):
        loads_scene(text)


def test_scene_from_dict_rejects_unknown_keys():
    d = s.make_case("dam-break-2d", dx=0.05).to_dict()
    d["tanks"][0]["hii"] = d["tanks"][0]["hi"]
    with pytest.raises(s.SceneError, match=r"Scene.tanks\[0\] has no key 'hii' .*'hi'"):
        s.Scene.from_dict(d)
    with pytest.raises(s.SceneError, match="dim must be 2 or 3"):
        s.Scene(dim=2.0, dx=0.1)
    with pytest.raises(s.SceneError, match="gravity must be a sequence"):
        s.Scene(dim=2, dx=0.1, gravity="01")


def test_a_tiny_dx_is_refused_before_anything_is_built(monkeypatch):
    def no_sampling(*a, **k):
        raise AssertionError("the lattice was sampled")

    monkeypatch.setattr("sphnumba.scene.scene.lattice_points", no_sampling)
    data = s.make_case("hydrostatic-tank-3d", dx=0.1)
    text = dumps_scene(data).replace("dx = 0.1 ", "dx = 1e-9 ")
    with pytest.raises(SceneFileError, match=r"dx = 1e-09: the scene would hold about 1e\+27"):
        loads_scene(text)
    small = Limits(max_particles=1000)
    with pytest.raises(SceneFileError, match="over the limit of 1000"):
        loads_scene(dumps_scene(data), limits=small)


def write_mesh(path):
    """A valid ASCII STL: a tetrahedron of 0.1 m edges."""
    v = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    lines = ["solid tet"]
    for f in faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {v[k][0]} {v[k][1]} {v[k][2]}" for k in f]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join(lines + ["endsolid tet", ""]))


# -- solids, vortex, emitters: the schema is settled, the Scene may not hold them yet --------
FEATURES = {
    "solids": [{"mesh": "box.stl", "translate": [0.1, 0.2], "scale": 2.0,
                "rotate": [0.0, 0.0, 30.0]}],
    "vortex": {"centre": [1.0, 0.5], "strength": -2.0, "radius": 0.3},
    "emitters": [{"position": [2.0, 1.0], "direction": [-1.0, 0.0], "speed": 1.5,
                  "width": 0.1}],
}
FEATURE_ERRORS = [
    ("solids", ("solids", 0, "scale"), 0.0, "solids[0].scale", "in (0, 1e+06]"),
    ("solids", ("solids", 0, "mesh"), "missing.stl", "solids[0].mesh", "no such mesh file"),
    ("solids", ("solids", 0, "rotate"), [0.0, 90.0], "solids[0].rotate", "3 finite"),
    ("solids", ("solids", 0, "translate"), [0.0, 0.0, 0.0], "solids[0].translate", "2 finite"),
    ("solids", ("solids", 0, "colour"), "red", "solids[0].colour", "unknown key"),
    ("solids", ("solids", 0, "layers"), 0, "solids[0].layers", "integer in [1, 10]"),
    ("vortex", ("vortex", "radius"), -0.3, "vortex.radius", "in (0, 1e+06] [m]"),
    ("vortex", ("vortex", "axis"), [0.0, 0.0, 1.0], "vortex.axis", "leave axis out"),
    ("vortex", ("vortex", "strength"), DELETE, "vortex.strength", "is missing"),
    ("vortex", ("vortex", "enabled"), "yes", "vortex.enabled", "true or false"),
    ("emitters", ("emitters", 0, "rate"), 0.15, "emitters[0]", "exactly two"),
    ("emitters", ("emitters", 0, "radius"), 0.1, "emitters[0].radius", "given by width"),
    ("emitters", ("emitters", 0, "direction"), [0.0, 0.0], "emitters[0].direction", "zero"),
    ("emitters", ("emitters", 0, "speed"), -1.0, "emitters[0].speed", "in (0, 2.99792e+08] [m/s]"),
]


@pytest.mark.parametrize("feature,path,value,field,rule", FEATURE_ERRORS,
                         ids=[e[3] + ":" + e[4] for e in FEATURE_ERRORS])
def test_feature_tables_are_validated(feature, path, value, field, rule, tmp_path):
    write_mesh(tmp_path / "box.stl")
    data = {**base_data(), feature: copy.deepcopy(FEATURES[feature])}
    setp(data, path, value)
    with pytest.raises(SceneFileError) as e:
        loads_scene(toml_text(data), base_dir=tmp_path)
    assert not isinstance(e.value, SceneFeatureUnsupported), str(e.value)
    assert e.value.field == field and rule in str(e.value), str(e.value)


@pytest.mark.parametrize("feature", list(FEATURES))
def test_valid_feature_tables_need_a_scene_that_holds_them(feature, tmp_path):
    write_mesh(tmp_path / "box.stl")
    data = {**base_data(), feature: FEATURES[feature]}
    method = {"solids": "add_solid", "vortex": "set_vortex", "emitters": "add_emitter"}[feature]
    if hasattr(s.Scene, method):
        pytest.skip(f"this Scene has {method}; the loader hands the table to it")
    with pytest.raises(SceneFeatureUnsupported, match=rf"{feature} = .*Scene.{method}"):
        loads_scene(toml_text(data), base_dir=tmp_path)


def test_feature_tables_map_onto_the_scene_methods(tmp_path, monkeypatch):
    write_mesh(tmp_path / "box.stl")
    calls = []
    monkeypatch.setattr(s.Scene, "add_solid", lambda self, mesh, **kw: calls.append(
        ("add_solid", mesh, kw)), raising=False)
    monkeypatch.setattr(s.Scene, "set_vortex", lambda self, **kw: calls.append(
        ("set_vortex", kw)), raising=False)
    monkeypatch.setattr(s.Scene, "add_emitter", lambda self, **kw: calls.append(
        ("add_emitter", kw)), raising=False)
    loads_scene(toml_text({**base_data(), **FEATURES}), base_dir=tmp_path)
    # emitters go first: what they emit enters the size checks made before solids are sampled
    assert calls == [
        ("add_emitter", dict(position=(2.0, 1.0), direction=(-1.0, 0.0), speed=1.5,
                             rate=pytest.approx(0.15, rel=1e-15), size=0.1)),
        ("add_solid", str(tmp_path / "box.stl"), dict(translate=(0.1, 0.2), scale=2.0,
                                                      rotate=(0.0, 0.0, 30.0), name="box",
                                                      layers=None)),
        ("set_vortex", dict(centre=(1.0, 0.5), strength=-2.0, radius=0.3, enabled=True)),
    ]

    def unreadable(self, mesh, **kw):
        raise RuntimeError("not an STL")

    monkeypatch.setattr(s.Scene, "add_solid", unreadable)
    with pytest.raises(SceneFileError, match=r'solids\[0\].mesh = "box.stl": .*box.stl '
                                             r'cannot be read as a mesh \(RuntimeError: not'):
        loads_scene(toml_text({**base_data(), "solids": FEATURES["solids"]}), base_dir=tmp_path)


def test_emitter_derives_the_third_of_speed_rate_and_size():
    scene3 = s.make_case("hydrostatic-tank-3d", dx=0.1)
    data = scene_file_data(scene3, RunSettings(t_end=0.1))
    data["emitters"] = [{"position": [0.5, 0.5, 1.1], "direction": [0, 0, -1], "rate": 0.02,
                         "radius": 0.06}]
    (em,) = loads_scene(toml_text(data)).scene.emitters
    assert em.speed == pytest.approx(0.02 / (math.pi * 0.06**2), rel=1e-12)
    assert (em.rate, em.size) == (pytest.approx(0.02, rel=1e-15), 0.06)


def test_solids_of_a_scene_are_written_relative_to_the_file(tmp_path):
    (tmp_path / "meshes").mkdir()
    mesh = tmp_path / "meshes" / "box.stl"
    write_mesh(mesh)
    scene = s.make_case("dam-break-2d", dx=0.05)
    scene.solids = [SimpleNamespace(mesh=str(mesh), translate=(0.1, 0.2), scale=2.0,
                                    rotate=(0.0, 0.0, 30.0), name="box")]
    path = save_scene_file(tmp_path / "with_solid.toml", scene, RunSettings(t_end=0.1))
    written = tomllib.loads(path.read_text())["solids"]
    assert written == [{"mesh": "meshes/box.stl", "translate": [0.1, 0.2], "scale": 2.0,
                        "rotate": [0.0, 0.0, 30.0], "name": "box"}]
    if not hasattr(s.Scene, "add_solid"):
        with pytest.raises(SceneFeatureUnsupported) as e:
            load_scene_file(path)
        assert e.value.value[0]["mesh"] == str(mesh)


def test_a_solids_layers_go_through_the_file(tmp_path, monkeypatch):
    # layers = 1 (the one-layer model) written, read back and handed to add_solid
    (tmp_path / "meshes").mkdir()
    mesh = tmp_path / "meshes" / "box.stl"
    write_mesh(mesh)
    scene = s.make_case("dam-break-2d", dx=0.05)
    scene.solids = [SimpleNamespace(mesh=str(mesh), translate=(0.1, 0.2), scale=2.0,
                                    rotate=(0.0, 0.0, 30.0), name="box", layers=1)]
    path = save_scene_file(tmp_path / "with_layers.toml", scene, RunSettings(t_end=0.1))
    assert tomllib.loads(path.read_text())["solids"][0]["layers"] == 1
    calls = []
    monkeypatch.setattr(s.Scene, "add_solid", lambda self, mesh, **kw: calls.append(kw),
                        raising=False)
    load_scene_file(path)
    assert [c["layers"] for c in calls] == [1]


# -- fuzzing the reader ------------------------------------------------------------------------
FUZZ_LIMITS = Limits(max_particles=20_000, max_cells=200_000)


def valid_bases():
    sc3 = s.make_case("hydrostatic-tank-3d", dx=0.1)
    d3 = scene_file_data(sc3, RunSettings(t_end=0.1, skin=0.01, rebuild_every=2))
    d3["domain"] = {"lo": [-0.5, -0.5, -0.5], "hi": [1.5, 1.5, 2.0]}
    d2 = base_data()
    d2f = {**base_data(), **copy.deepcopy(FEATURES)}
    return [d2, d3, d2f]


def weird_value(rng: random.Random):
    depth = rng.choice([10, 200, 3000])
    return rng.choice([
        lambda: None, lambda: True, lambda: 0, lambda: -0.0, lambda: 1, lambda: -1,
        lambda: 1e308, lambda: -1e308, lambda: 1e-320, lambda: 10**400, lambda: -(10**400),
        lambda: 2**63, lambda: math.nan, lambda: math.inf, lambda: "",
        lambda: "x" * rng.choice([3, 5000, 200_000]), lambda: "y+", lambda: "top",
        lambda: [rng.uniform(-2, 2) for _ in range(rng.choice([1, 2, 3, 4, 20_000]))],
        lambda: [0.0, 0.0], lambda: [1.0, 1.0, 1.0], lambda: {"lo": [0, 0], "hi": [1, 1]},
        lambda: {}, lambda: [{}], lambda: [[1.0, 2.0]], lambda: rng.uniform(-10, 10),
        lambda: rng.choice([1e-9, 1e-4, 0.02, 0.2, 5.0]), lambda: rng.randint(-5, 12),
        lambda: nested(depth, rng.random() < 0.5),
    ])()


def nested(depth, as_dict):
    v = 1.0
    for _ in range(depth):
        v = {"a": v} if as_dict else [v]
    return v


def paths(d, prefix=()):
    yield prefix
    if len(prefix) >= 6:  # not into the deep values a previous mutation put in
        return
    if isinstance(d, dict):
        for k, v in d.items():
            yield from paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield from paths(v, prefix + (i,))


def mutate(data, rng: random.Random):
    d = copy.deepcopy(data)
    for _ in range(rng.choice([1, 1, 2, 3])):
        where = [p for p in paths(d) if p]
        p = rng.choice(where)
        parent = d
        for k in p[:-1]:
            parent = parent[k]
        op = rng.random()
        if op < 0.15 and isinstance(parent, dict):
            del parent[p[-1]]
        elif op < 0.25 and isinstance(parent, dict):
            parent[rng.choice(["extra", "Dx", "lo", "hi", "open", "t_end"])] = weird_value(rng)
        else:
            parent[p[-1]] = weird_value(rng)
    return d


def text_mutations(text: str, rng: random.Random):
    b = bytearray(text.encode())
    for _ in range(rng.choice([1, 2, 5])):
        i = rng.randrange(len(b) + 1)
        op = rng.random()
        if op < 0.3 and b:
            b[min(i, len(b) - 1)] = rng.randrange(256)
        elif op < 0.5:
            del b[i:i + rng.randint(1, 20)]
        elif op < 0.7:
            b[i:i] = rng.choice([b"[", b"]", b"{", b"\"", b"=", b"\n[[blocks]]\n", b"\x00",
                                 b"1e999", b"9" * 5000, b",", b"nan", b"-", b"[" * 2000])
        else:
            lines = bytes(b).split(b"\n")
            j, k = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[j], lines[k] = lines[k], lines[j]
            b = bytearray(b"\n".join(lines))
    return bytes(b)


def fuzz_inputs(rng: random.Random):
    bases = valid_bases()
    texts = [(toml_text(d), "toml") for d in bases] + [(json_text(d), "json") for d in bases]
    for _ in range(150):
        yield bytes(rng.randrange(256) for _ in range(rng.randrange(400))), rng.choice(
            ["toml", "json"])
    for text, fmt in texts[:1] + texts[3:4]:
        step = max(1, len(text) // 400)
        for n in range(0, len(text) + 1, step):
            yield text[:n], fmt
    for _ in range(1500):
        d = mutate(rng.choice(bases), rng)
        fmt = rng.choice(["toml", "json"])
        try:
            yield (toml_text(d) if fmt == "toml" else json_text(d)), fmt
        except (RecursionError, ValueError):  # the test's own writers give up on some
            pass
    for _ in range(700):
        text, fmt = rng.choice(texts)
        yield text_mutations(text, rng), fmt
    for fmt in ("toml", "json"):
        yield "dx = " + "[" * 100_000 + "]" * 100_000, fmt
        yield '{"dx": ' + "[" * 100_000 + "]" * 100_000 + "}", fmt
        yield "dim = 2\ndx = " + "9" * 10_000, fmt


@pytest.fixture
def alarm():
    def stop(*a):
        raise TimeoutError("the fuzz test hung")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(120)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_fuzzed_files_parse_or_raise_a_clean_scene_error(tmp_path, monkeypatch, alarm):
    write_mesh(tmp_path / "box.stl")
    monkeypatch.chdir(tmp_path)
    rng = random.Random(20240611)
    outcomes = {"loaded": 0, "built": 0, "rejected": 0}
    # a hang is caught by the ``alarm`` fixture (SIGALRM after 120 s)
    for raw, fmt in fuzz_inputs(rng):
        try:
            sf = loads_scene(raw, fmt, base_dir=tmp_path, limits=FUZZ_LIMITS)
        except s.SceneError as e:
            assert str(e), "an error without a message"
            outcomes["rejected"] += 1
        except Exception as e:  # noqa: BLE001 - the point of the test
            pytest.fail(f"{type(e).__name__}: {e} for {fmt} input {raw[:300]!r}")
        else:
            outcomes["loaded"] += 1
            try:
                b = sf.scene.build()
                assert b.n_fluid + b.n_wall <= FUZZ_LIMITS.max_particles
                outcomes["built"] += 1
            except s.SceneError:
                pass
            except Exception as e:  # noqa: BLE001
                pytest.fail(f"build: {type(e).__name__}: {e} for {fmt} input {raw[:300]!r}")
    # nothing written: only the mesh the feature tables point at is there
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.stl"]
    # the mutations must reach the validator, not only the parsers
    assert outcomes["built"] >= 50 and outcomes["rejected"] >= 1000, outcomes


# -- the command line ---------------------------------------------------------------------------
def test_cli_runs_a_scene_file_with_its_settings_and_overrides(tmp_path, capsys):
    scene = s.make_case("dam-break-2d", dx=0.05)
    run = RunSettings(t_end=1.0, neighbours="linked_list", output="out.h5", output_every=0.02)
    path = save_scene_file(tmp_path / "db.toml", scene, run)
    rc = main(["run", str(path), "--t-end", "0.01", "--every", "0.005", "--quiet"])
    assert rc == 0, capsys.readouterr().err
    r = s.load(tmp_path / "out.h5")
    assert r.run["neighbours"] == "linked_list"  # from the file
    assert r.scene == scene
    assert np.allclose(r.times, [0.0, 0.005, 0.01], atol=1e-3)  # the overrides
    assert r.times[-1] == pytest.approx(0.01, abs=1e-12)


def test_cli_rejects_a_bad_scene_file_before_any_work(tmp_path, capsys, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("a Simulation was built")

    monkeypatch.setattr(s.Simulation, "__init__", boom)
    data = base_data()
    data["run"]["backend"] = "gpu"
    path = tmp_path / "bad.toml"
    path.write_text(toml_text(data))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: run.backend = \"gpu\": must be one of 'cpu', 'cuda'" in err
    assert main(["run", str(path), "--backend", "cpu", "--t-end", "-1"]) == 2
    assert "run.t_end = -1.0: must be a finite number > 0" in capsys.readouterr().err
    assert main(["run", "no-such-case"]) == 2
    assert "dam-break-2d" in capsys.readouterr().err
    assert main(["run", "dam-break-2d", "--dx", "1e-6"]) == 2
    assert "particles" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
