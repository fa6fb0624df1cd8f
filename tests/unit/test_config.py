"""Scene loading and validation (cosmo_spmhd.config, cosmo_spmhd.parameters)."""

from __future__ import annotations

import pickle
import tomllib

import pytest

from cosmo_spmhd import config, parameters
from cosmo_spmhd.config import (
    REQUIRED,
    Param,
    Scene,
    SceneError,
    Section,
    load_scene,
    load_scene_flat,
    load_scene_text,
    write_parameter_docs,
)

MINIMAL = """
[TimeIntegration]
time_end = 2.0
"""


def errors_of(text, name="scene.toml", overrides=()):
    with pytest.raises(SceneError) as info:
        load_scene_text(text, name=name, overrides=overrides)
    return info.value


def only_issue(err, kind):
    found = [i for i in err.issues if i.kind == kind]
    assert found, f"no {kind} issue in:\n{err}"
    return found[0]


def assert_names(line, *parts):
    for part in parts:
        assert part in line, f"{part!r} missing from {line!r}"


# ---------------------------------------------------------------- defaults


def test_minimal_scene_fills_defaults():
    s = load_scene_text(MINIMAL)
    assert isinstance(s, Scene)
    assert s["TimeIntegration"].time_end == 2.0
    assert isinstance(s["TimeIntegration"]["time_end"], float)
    assert s["SPH"].resolution_eta == 1.2348
    assert s["SPH"]["kernel"] == "cubic_spline"
    assert s["EoS"].adiabatic_index == 1.6666666666666667
    assert s["Scheme"].mhd == "direct_induction"
    assert s["Scheme"].velocity == "prescribed"
    assert s["MHD"].resistive_eta == 0.0
    assert s["PrescribedVelocity"].flow == "roberts"
    assert s["InitialConditions"].n_side == 32
    assert s["SPH:h_max"] == 0.0
    assert s.enabled("MHD") and s.enabled("PrescribedVelocity")
    assert s.unused() == {}
    # every declared key of every enabled section is present
    for sec in parameters.SECTIONS:
        if s.enabled(sec.name):
            assert set(s[sec.name]) == set(sec.params)


def test_int_accepted_for_float_and_converted():
    s = load_scene_text("[TimeIntegration]\ntime_end = 3\n[MHD]\nresistive_eta = 1\n")
    assert s["TimeIntegration"].time_end == 3.0
    assert type(s["TimeIntegration"].time_end) is float
    assert type(s["MHD"].resistive_eta) is float


def test_section_values_read_only_and_attribute_errors():
    s = load_scene_text(MINIMAL)
    sph = s["SPH"]
    with pytest.raises(AttributeError):
        sph.resolution_eta = 2.0
    with pytest.raises(TypeError):
        sph["resolution_eta"] = 2.0
    with pytest.raises(AttributeError, match="resolution_eta"):
        sph.resolution_etta
    with pytest.raises(KeyError, match="did you mean 'resolution_eta'"):
        sph["resolution_etta"]
    with pytest.raises(KeyError, match="did you mean 'SPH'"):
        s["SHP"]
    with pytest.raises(KeyError):
        s.enabled("Mhd")  # an undeclared name is not silently "disabled"


# ---------------------------------------------------------------- error kinds


def test_unknown_section():
    err = errors_of(MINIMAL + "[SPHH]\nresolution_eta = 1.2\n")
    line = str(only_issue(err, "unknown_section"))
    assert_names(line, "scene.toml", "[SPHH]", "did you mean [SPH]", "known sections", "InitialConditions")


def test_reserved_section_is_not_implemented():
    err = errors_of(MINIMAL + "[FOF]\nbasename = \"fof\"\n")
    assert_names(str(only_issue(err, "reserved_section")), "scene.toml", "[FOF]", "not implemented")


def test_unknown_key_with_typo_suggestion():
    err = errors_of(MINIMAL + "[SPH]\nresolution_etta = 1.3\n")
    line = str(only_issue(err, "unknown_key"))
    assert_names(line, "scene.toml", "[SPH]", "resolution_etta", "1.3",
                 "did you mean 'resolution_eta'?", "known keys in [SPH]", "CFL_condition")


def test_unknown_key_in_wrong_section_names_owner():
    err = errors_of(MINIMAL + "[SPH]\nresistive_eta = 0.1\n")
    line = str(only_issue(err, "unknown_key"))
    assert_names(line, "[SPH] resistive_eta", "[MHD]")


def test_top_level_key_outside_section():
    err = errors_of("time_end = 1.0\n" + MINIMAL)
    line = str(only_issue(err, "toplevel"))
    assert_names(line, "scene.toml", "time_end", "[TimeIntegration]")


def test_disabled_section():
    text = "[Scheme]\nmhd = 'none'\n" + MINIMAL + "[MHD]\nresistive_eta = 0.1\n"
    err = errors_of(text)
    line = str(only_issue(err, "disabled_section"))
    assert_names(line, "scene.toml",
                 "section [MHD] is only allowed when Scheme:mhd != 'none' (here Scheme:mhd = 'none')")


def test_disabled_section_not_filled_and_not_accessible():
    s = load_scene_text("[Scheme]\nmhd = 'none'\nvelocity = 'evolved'\n" + MINIMAL)
    assert not s.enabled("MHD") and not s.enabled("PrescribedVelocity")
    assert "MHD" not in s
    assert "MHD" not in s.sections()
    with pytest.raises(KeyError, match=r"disabled.*Scheme:mhd != 'none'.*Scheme:mhd = 'none'"):
        s["MHD"]
    assert not any(k.startswith("MHD:") for k in s.flatten())
    assert "[MHD]" not in s.to_toml()


def test_missing_required_key():
    err = errors_of("[SPH]\nresolution_eta = 1.2\n")
    line = str(only_issue(err, "missing"))
    assert_names(line, "scene.toml", "[TimeIntegration] time_end", "required", "float > 0")


@pytest.mark.parametrize(
    "section, key, value, expected",
    [
        ("SPH", "resolution_eta", "'big'", "float in [0.8, 3]"),
        ("SPH", "resolution_eta", "true", "float in [0.8, 3]"),  # a bool is never a number
        ("InitialConditions", "n_side", "32.0", "int in [4, 512]"),  # a float is never an int
        ("InitialConditions", "seed", "false", "int >= 0"),
        ("Scheme", "cosmology", "0", "bool"),
        ("Snapshots", "basename", "3", "str"),
        ("MHD", "resistive_eta", "[0.1]", "float >= 0"),
    ],
)
def test_wrong_type(section, key, value, expected):
    text = MINIMAL + f"[{section}]\n{key} = {value}\n"
    err = errors_of(text)
    issue = only_issue(err, "type")
    line = str(issue)
    assert (issue.section, issue.key) == (section, key)
    assert_names(line, "scene.toml", f"[{section}] {key} = ", "wrong type", "allowed", expected)


@pytest.mark.parametrize(
    "section, key, value, allowed",
    [
        ("SPH", "resolution_eta", "5.0", "[0.8, 3]"),
        ("SPH", "resolution_eta", "0.5", "[0.8, 3]"),
        ("SPH", "h_tolerance", "0.0", "(0, 0.1]"),  # exclusive lower bound
        ("SPH", "CFL_condition", "1.5", "(0, 1]"),
        ("EoS", "adiabatic_index", "1", "(1, 10]"),
        ("MHD", "resistive_eta", "-0.1", ">= 0"),
        ("InitialConditions", "n_side", "2", "[4, 512]"),
        ("InitialConditions", "beltrami_k", "0", ">= 1"),
        ("TimeIntegration", "max_steps", "-1", ">= 0"),
        ("DomainDecomposition", "rebalance_threshold", "0", "(0, 10]"),
        ("MHD", "resistive_eta", "nan", ">= 0"),
    ],
)
def test_out_of_range(section, key, value, allowed):
    if section == "TimeIntegration":
        text = MINIMAL + f"{key} = {value}\n"
    else:
        text = MINIMAL + f"[{section}]\n{key} = {value}\n"
    err = errors_of(text)
    issue = only_issue(err, "range")
    assert (issue.section, issue.key) == (section, key)
    assert_names(str(issue), "scene.toml", f"[{section}] {key} = {value}", "out of range", allowed)


def test_boundaries_inclusive_accepted():
    s = load_scene_text(MINIMAL + "[SPH]\nresolution_eta = 3.0\nh_tolerance = 0.1\nneighbour_skin = 0\n"
                        "[InitialConditions]\nn_side = 4\nlattice_perturbation = 0.5\n")
    assert s["SPH"].resolution_eta == 3.0
    assert s["InitialConditions"].n_side == 4


def test_choice_not_allowed_with_suggestion():
    err = errors_of(MINIMAL + "[SPH]\nkernel = 'wendland_c4'\n")
    issue = only_issue(err, "choice")
    assert_names(str(issue), "scene.toml", "[SPH] kernel = 'wendland_c4'", "not allowed",
                 "'cubic_spline'", "'quintic_spline'", "'wendland_c2'", "did you mean 'wendland_c2'?")


def test_malformed_overrides():
    for bad, hint in [("SPH:resolution_eta", "no '='"),
                      ("resolution_eta=1.3", "Section:key"),
                      ("SPH:=1.3", "empty"),
                      ("MHD:resistive_eta:0.1", "did you mean MHD:resistive_eta=0.1")]:
        err = errors_of(MINIMAL, overrides=[bad])
        line = str(only_issue(err, "override"))
        assert_names(line, "scene.toml", repr(bad), "Section:key=value", hint)


def test_all_errors_reported_together():
    text = """
[Scheme]
mhd = 'none'
[MHD]
resistive_eta = 0.1
[SPH]
resolution_etta = 1.2
CFL_condition = 2.0
kernel = 'cubic'
[Foo]
x = 1
[InitialConditions]
n_side = 32.0
"""
    err = errors_of(text, name="runs/x/bad.toml", overrides=["SPH:h_max=-1", "oops"])
    kinds = err.kinds
    for kind in ["override", "unknown_section", "unknown_key", "range", "choice", "missing", "type",
                 "disabled_section"]:
        assert kind in kinds, (kind, str(err))
    lines = str(err).splitlines()
    assert lines[0].startswith("invalid scene runs/x/bad.toml")
    assert len(lines) == 1 + len(err.issues)
    assert all("runs/x/bad.toml" in ln for ln in lines)
    assert isinstance(err, ValueError)
    # the 'cubic' typo gets the unique prefix match as suggestion
    assert "did you mean 'cubic_spline'?" in str(err)
    # the override that set a bad value is named
    assert "(set by override 'SPH:h_max=-1')" in str(err)


def test_invalid_scheme_does_not_cause_spurious_disabled_errors():
    text = "[Scheme]\nmhd = 'vector_potential'\n" + MINIMAL + "[MHD]\nresistive_eta = -1.0\n"
    err = errors_of(text)
    assert "disabled_section" not in err.kinds
    assert err.kinds.count("choice") == 1
    assert any(i.kind == "range" and i.key == "resistive_eta" for i in err.issues)


def test_not_toml():
    err = errors_of("[SPH\nresolution_eta = 1.2\n")
    assert err.kinds == ["toml"]
    assert "scene.toml" in str(err)


def test_missing_file(tmp_path):
    with pytest.raises(SceneError, match="cannot read scene file"):
        load_scene(tmp_path / "nope.toml")


# ---------------------------------------------------------------- cross-checks


def test_file_load_requires_file_name():
    err = errors_of(MINIMAL + "[InitialConditions]\nparticle_load = 'file'\n")
    issue = only_issue(err, "check")
    assert (issue.section, issue.key) == ("InitialConditions", "file_name")
    assert_names(str(issue), "scene.toml", "[InitialConditions] file_name = ''", "particle_load = 'file'")
    s = load_scene_text(MINIMAL + "[InitialConditions]\nparticle_load = 'file'\nfile_name = 'ics.hdf5'\n")
    assert s["InitialConditions"].file_name == "ics.hdf5"


def test_abc_eigenmode_seed_requires_the_abc_flow():
    seed = "[InitialConditions]\nmagnetic_field = 'abc_eigenmode'\n"
    issue = only_issue(errors_of(MINIMAL + seed), "check")
    assert (issue.section, issue.key) == ("InitialConditions", "magnetic_field")
    assert_names(str(issue), "magnetic_field = 'abc_eigenmode'", "PrescribedVelocity:flow = 'abc'")
    abc = "[PrescribedVelocity]\nflow = 'abc'\n"
    issue = only_issue(errors_of(MINIMAL + abc + seed + "box_size = 1.0\n"), "check")
    assert_names(str(issue), "box_size = 2 pi")
    issue = only_issue(errors_of(MINIMAL + abc + seed + "[MHD]\nresistive_eta = 0.0\n"), "check")
    assert (issue.section, issue.key) == ("MHD", "resistive_eta")
    s = load_scene_text(MINIMAL + abc + seed + "[MHD]\nresistive_eta = 0.05\n")
    assert s["InitialConditions"].magnetic_field == "abc_eigenmode"


def test_roberts_eigenmode_seed_requires_the_roberts_flow():
    seed = "[InitialConditions]\nmagnetic_field = 'roberts_eigenmode'\n"
    abc = "[PrescribedVelocity]\nflow = 'abc'\n"
    issue = only_issue(errors_of(MINIMAL + abc + seed), "check")
    assert_names(str(issue), "magnetic_field = 'roberts_eigenmode'", "PrescribedVelocity:flow = 'roberts'")
    roberts = "[PrescribedVelocity]\nflow = 'roberts'\n"
    s = load_scene_text(MINIMAL + roberts + seed + "[MHD]\nresistive_eta = 0.15\n")
    assert s["InitialConditions"].magnetic_field == "roberts_eigenmode"


def test_time_end_after_time_begin():
    err = errors_of("[TimeIntegration]\ntime_begin = 3.0\ntime_end = 2.0\n")
    issue = only_issue(err, "check")
    assert_names(str(issue), "[TimeIntegration] time_end = 2.0", "time_begin = 3.0")


def test_dt_min_below_dt_max():
    err = errors_of("[TimeIntegration]\ntime_end = 2.0\ndt_min = 0.5\ndt_max = 0.1\n")
    assert_names(str(only_issue(err, "check")), "[TimeIntegration] dt_min = 0.5", "dt_max = 0.1")


def test_prescribed_velocity_requires_no_hydro():
    err = errors_of("[Scheme]\nhydro = 'sphenix'\n" + MINIMAL)
    issue = only_issue(err, "check")
    assert_names(str(issue), "[Scheme] hydro = 'sphenix'", "velocity = 'prescribed'", "hydro = 'none'")
    s = load_scene_text("[Scheme]\nhydro = 'sphenix'\nvelocity = 'evolved'\n" + MINIMAL)
    assert not s.enabled("PrescribedVelocity")


COSMO = """
[Scheme]
hydro = "sphenix"
velocity = "evolved"
cosmology = true
[Cosmology]
h = 0.681
a_begin = 0.015625
Omega_cdm = 0.2574
Omega_b = 0.0486
Omega_lambda = 0.693922
[Snapshots]
delta_time = 2.0
[Statistics]
delta_time = 1.05
"""


def test_cosmology_section_needs_the_scheme_switch():
    err = errors_of(MINIMAL + "[Cosmology]\nh = 0.7\n")
    assert_names(str(only_issue(err, "disabled_section")), "[Cosmology]", "Scheme:cosmology == true")


def test_cosmological_scene_runs_in_ln_a_without_time_end():
    s = load_scene_text(COSMO)
    c = s["Cosmology"]
    assert (c.a_end, c.w_0, c.w_a, c.N_ur) == (1.0, -1.0, 0.0, 0.0)
    assert "time_end" not in s["TimeIntegration"]


@pytest.mark.parametrize("extra, section, key, words", [
    ("[TimeIntegration]\ntime_end = 2.0\n", "TimeIntegration", "time_end", "leave it out"),
    ("[TimeIntegration]\ntime_begin = 1.0\n", "TimeIntegration", "time_begin", "leave it out"),
    ("[Snapshots]\ntime_first = 1.0\n", "Snapshots", "time_first", "leave it out"),
    ("[EoS]\nadiabatic_index = 1.4\n", "EoS", "adiabatic_index", "5/3"),
])
def test_cosmological_scene_rejects_keys_it_does_not_use(extra, section, key, words):
    text = COSMO.replace("[Snapshots]\n", "") if section == "Snapshots" else COSMO
    if section == "Snapshots":
        text += "[Snapshots]\ndelta_time = 2.0\n" + extra.split("\n", 1)[1]
    else:
        text += extra
    issue = only_issue(errors_of(text), "check")
    assert (issue.section, issue.key) == (section, key)
    assert_names(str(issue), words)


def test_cosmological_output_intervals_are_ratios():
    err = errors_of(COSMO.replace("delta_time = 1.05", "delta_time = 0.5"))
    issue = only_issue(err, "check")
    assert (issue.section, issue.key) == ("Statistics", "delta_time")
    assert_names(str(issue), "ratio", "float > 1")


def test_cosmology_needs_evolved_velocity_and_a_span():
    err = errors_of(COSMO.replace('velocity = "evolved"', 'velocity = "prescribed"').replace(
        'hydro = "sphenix"', 'hydro = "none"').replace("a_begin = 0.015625", "a_begin = 0.015625\na_end = 0.01"))
    keys = {(i.section, i.key) for i in err.issues}
    assert ("Scheme", "cosmology") in keys and ("Cosmology", "a_end") in keys


def test_cosmology_with_gravity_needs_comoving_softenings():
    text = COSMO.replace('cosmology = true', 'cosmology = true\ngravity = "pm"') + \
        "[Gravity]\nmesh_side_length = 16\nmax_physical_DM_softening = 0.1\nmax_physical_baryon_softening = 0.1\n"
    keys = {(i.section, i.key) for i in errors_of(text).issues}
    assert keys == {("Gravity", "comoving_DM_softening"), ("Gravity", "comoving_baryon_softening")}


def test_cross_check_skipped_when_key_already_bad():
    err = errors_of("[TimeIntegration]\ntime_begin = 'x'\ntime_end = 2.0\n")
    assert err.kinds == ["type"]


# ---------------------------------------------------------------- overrides


def test_overrides_applied_and_parsed():
    s = load_scene_text(MINIMAL, overrides=[
        "MHD:resistive_eta=0.1",
        "InitialConditions:particle_load=glass",
        "InitialConditions:magnetic_field = random_potential",
        "InitialConditions:n_side=16",
        "Scheme:metrics=false",
        "Snapshots:basename=2024",          # a str key keeps the text
        "Snapshots:subdir=\"out dir\"",     # quoted TOML string
        "Statistics:delta_time=1e-2",
    ])
    assert s["MHD"].resistive_eta == 0.1
    assert s["InitialConditions"].particle_load == "glass"
    assert s["InitialConditions"].magnetic_field == "random_potential"
    assert s["InitialConditions"].n_side == 16
    assert s["Scheme"].metrics is False
    assert s["Snapshots"].basename == "2024"
    assert s["Snapshots"].subdir == "out dir"
    assert s["Statistics"].delta_time == 0.01
    assert s.overrides[0] == "MHD:resistive_eta=0.1"


def test_overrides_type_checked():
    err = errors_of(MINIMAL, overrides=["MHD:resistive_eta=abc", "InitialConditions:n_side=16.0"])
    assert err.kinds == ["type", "type"]
    assert_names(str(err), "[MHD] resistive_eta = 'abc'", "(set by override 'MHD:resistive_eta=abc')",
                 "[InitialConditions] n_side = 16.0")
    err = errors_of(MINIMAL, overrides=["MHD:resistive_etaa=0.1"])
    assert_names(str(only_issue(err, "unknown_key")), "did you mean 'resistive_eta'?")


def test_override_can_disable_a_section():
    text = MINIMAL + "[MHD]\nresistive_eta = 0.1\n"
    err = errors_of(text, overrides=["Scheme:mhd=none"])
    assert err.kinds == ["disabled_section"]


def test_with_overrides_returns_new_scene():
    s = load_scene_text(MINIMAL, name="a.toml", overrides=["MHD:resistive_eta=0.1"])
    t = s.with_overrides(["SPH:resolution_eta=1.5"])
    assert s["SPH"].resolution_eta == 1.2348
    assert t["SPH"].resolution_eta == 1.5
    assert t["MHD"].resistive_eta == 0.1  # earlier overrides kept
    assert t.overrides == ("MHD:resistive_eta=0.1", "SPH:resolution_eta=1.5")
    u = t.with_overrides(["MHD:resistive_eta=0.2"])  # later wins
    assert u["MHD"].resistive_eta == 0.2
    with pytest.raises(SceneError, match="a.toml"):
        s.with_overrides(["SPH:resolution_eta=9"])


# ---------------------------------------------------------------- round trips


FULL = """
[Scheme]
metrics = false
[SPH]
kernel = "wendland_c2"
resolution_eta = 1.5
[MHD]
resistive_eta = 0.05
[PrescribedVelocity]
flow = "abc"
[TimeIntegration]
time_end = 20
max_steps = 100
[Snapshots]
basename = "roberts \\"q\\""
subdir = "snaps/run1"
[InitialConditions]
seed = 7
B_rms_over_B_eq = 1e-6
"""


def test_flatten_values_are_strings():
    s = load_scene_text(FULL)
    flat = s.flatten()
    assert flat["SPH:resolution_eta"] == "1.5"
    assert flat["TimeIntegration:time_end"] == "20.0"
    assert flat["TimeIntegration:max_steps"] == "100"
    assert flat["Scheme:metrics"] == "false"
    assert flat["SPH:kernel"] == "wendland_c2"
    assert all(isinstance(v, str) for v in flat.values())
    n = sum(len(sec.params) for sec in parameters.SECTIONS if s.enabled(sec.name))
    assert len(flat) == n


def test_flatten_to_toml_round_trip():
    s = load_scene_text(FULL, overrides=["EoS:isothermal_internal_energy=0.3333333333333333"])
    text = s.to_toml()
    tomllib.loads(text)  # valid TOML
    t = load_scene_text(text)
    assert t.flatten() == s.flatten()
    assert t == s
    assert load_scene_text(s.to_toml(comments=True)).flatten() == s.flatten()


def test_flat_round_trip_for_snapshots():
    s = load_scene_text(FULL, overrides=["Snapshots:basename=2024"])
    flat = {k: v.encode() for k, v in s.flatten().items()}  # as read back from HDF5
    t = load_scene_flat(flat)
    assert t.flatten() == s.flatten()
    assert t["Snapshots"].basename == "2024"


def test_load_scene_from_file(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_text(FULL)
    s = load_scene(p, overrides=["SPH:CFL_condition=0.2"])
    assert s.path == p
    assert s["SPH"].CFL_condition == 0.2
    p.write_text(FULL + "[Bogus]\n")
    with pytest.raises(SceneError) as info:
        load_scene(p)
    assert str(p) in str(info.value)


def test_scene_pickles():
    s = load_scene_text(FULL)
    t = pickle.loads(pickle.dumps(s))
    assert t == s and t.flatten() == s.flatten()
    assert t["SPH"].kernel == "wendland_c2"
    err = pickle.loads(pickle.dumps(errors_of(MINIMAL + "[X]\n")))
    assert err.kinds == ["unknown_section"]


# ---------------------------------------------------------------- declarations


def test_param_declaration_checks():
    with pytest.raises(ValueError):
        Param("S", "k", float, 5.0, "doc", min=0.0, max=1.0)  # default out of range
    with pytest.raises(ValueError):
        Param("S", "k", int, 1.5, "doc")  # float default for an int
    with pytest.raises(ValueError):
        Param("S", "k", str, "c", "doc", choices=("a", "b"))
    with pytest.raises(TypeError):
        Param("S", "k", list, REQUIRED, "doc")
    assert Param("S", "k", float, 1, "doc").default == 1.0
    with pytest.raises(ValueError):
        Section("S", [Param("T", "k", float, 1.0)])
    with pytest.raises(ValueError):
        Section("S", [Param("S", "k", float, 1.0), Param("S", "k", int, 1)])


def test_every_declaration_has_doc_and_type():
    for p in parameters.SCHEMA.params():
        assert p.doc, p.name
        assert p.type in (float, int, str, bool)


def test_custom_enabled_if_callable():
    sch = config.Schema(
        [Section("Scheme", [Param("Scheme", "mode", str, "a", "mode", choices=("a", "b"))]),
         Section("Extra", [Param("Extra", "x", int, 1, "x")], enabled_if=lambda sc: sc["mode"] == "b",
                 enabled_doc="Scheme:mode = 'b'")],
    )
    s = load_scene_text("", schema=sch)
    assert not s.enabled("Extra")
    with pytest.raises(SceneError, match=r"only allowed when Scheme:mode = 'b' \(here Scheme:mode = 'a'\)"):
        load_scene_text("[Extra]\nx = 2\n", schema=sch)
    assert load_scene_text("[Scheme]\nmode = 'b'\n", schema=sch)["Extra"].x == 1


# ---------------------------------------------------------------- documentation


def test_families():
    for fam in ("roberts_flow", "abc_flow"):
        names = [s.name for s in config.family_sections(fam)]
        assert "MHD" in names and "PrescribedVelocity" in names
        assert names[0] == "Scheme"


def test_write_parameter_docs(tmp_path):
    readme = tmp_path / "runs" / "roberts_flow" / "README.md"
    assert write_parameter_docs(readme, "roberts_flow")
    text = readme.read_text()
    assert text.startswith("# ")
    assert config.DOCS_BEGIN in text and config.DOCS_END in text
    assert "| MHD | `resistive_eta` | float | `0.0` | >= 0 | L^2 T^-1 |" in text
    assert "| TimeIntegration | `time_end` | float | required | > 0 | T |" in text
    # every key of the family appears
    for sec in config.family_sections("roberts_flow"):
        for p in sec:
            assert f"| {sec.name} | `{p.key}` |" in text
    # only the marked block is replaced
    custom = "# My title\n\nHand-written intro.\n\n" + text[text.index(config.DOCS_BEGIN):].replace(
        "resistive_eta", "XXX") + "\nHand-written results.\n"
    readme.write_text(custom)
    assert write_parameter_docs(readme, "roberts_flow")
    new = readme.read_text()
    assert new.startswith("# My title\n\nHand-written intro.\n")
    assert new.endswith("\nHand-written results.\n")
    assert "XXX" not in new and "`resistive_eta`" in new
    assert not write_parameter_docs(readme, "roberts_flow")  # idempotent
    with pytest.raises(KeyError, match="roberts_flow"):
        write_parameter_docs(readme, "robert_flow")


def test_repository_readmes_are_current():
    assert config.write_all_parameter_docs(check=True) == []


def test_cli_check(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(MINIMAL)
    assert config.main(["check", str(p), "--set", "SPH:resolution_eta=1.3"]) == 0
    out = capsys.readouterr().out
    assert "resolution_eta = 1.3" in out
    assert config.main(["check", str(p), "--set", "SPH:resolution_eta=9"]) == 2
    assert "out of range" in capsys.readouterr().err
