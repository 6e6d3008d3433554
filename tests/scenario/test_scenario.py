"""Parameters and scenarios: validation, TOML round trip, metadata, and the documented table.

Every invalid parameter raises :class:`~twin.errors.ParameterError` naming the
parameter (the dotted TOML path when it came from a file), the value and the
expectation. A saved scenario loads back equal.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from twin.errors import ParameterError
from twin.scenario import (
    Effects,
    LuGreMode,
    ReducedOptions,
    Scenario,
    load_scenario,
    save_scenario,
    scenario_from_dict,
    scenario_to_dict,
)
from twin.scenario.parameters import InertiaBox, InertiaCase, LuGre, PlantParams, Transmission

DOCS = Path(__file__).resolve().parents[2] / "docs" / "model.md"
TABLE_BEGIN, TABLE_END = "<!-- parameter-table:begin -->", "<!-- parameter-table:end -->"


def _assert_names(err: ParameterError, name: str, value, expected_fragment: str):
    assert err.name == name
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(err.value)
    else:
        assert err.value == value
    assert expected_fragment in err.expected
    message = str(err)
    assert message.startswith(f"{name} = {err.value!r}")
    assert expected_fragment in message


# --- construction from Python ------------------------------------------------------------

PYTHON_CASES = [
    (lambda: Transmission(teeth_load=0), "teeth_load", 0, "teeth > 0"),
    (lambda: Transmission(teeth_drive_pinion=-12), "teeth_drive_pinion", -12, "teeth > 0"),
    (lambda: Transmission(teeth_idler_top=36.0), "teeth_idler_top", 36.0, "whole number"),
    (lambda: PlantParams(K_L=0.0), "K_L", 0.0, "> 0"),
    (lambda: PlantParams(K_L=-8.45), "K_L", -8.45, "> 0"),
    (lambda: PlantParams(K_drive_belt=0.0), "K_drive_belt", 0.0, "> 0"),
    (lambda: PlantParams(K_L=math.inf), "K_L", math.inf, "finite"),
    (lambda: PlantParams(K_L=math.nan), "K_L", math.nan, "finite"),
    (lambda: PlantParams(J_idler_top=0.0), "J_idler_top", 0.0, "> 0"),
    (lambda: PlantParams(J_idler_bottom=-8e-6), "J_idler_bottom", -8e-6, "> 0"),
    (lambda: PlantParams(backlash=-0.021), "backlash", -0.021, ">= 0"),
    (lambda: PlantParams(c_l=-0.05), "c_l", -0.05, ">= 0"),
    (lambda: PlantParams(torque_limit=0.0), "torque_limit", 0.0, "> 0"),
    (lambda: PlantParams(encoder_counts=0), "encoder_counts", 0, "counts > 0"),
    (lambda: PlantParams(mean_speed_load="fast"), "mean_speed_load", "fast", "finite real number"),
    (lambda: LuGre(sigma0=0.0), "sigma0", 0.0, "> 0"),
    (lambda: LuGre(sigma1=-1.0), "sigma1", -1.0, ">= 0"),
    (lambda: LuGre(static=0.005), "static", 0.005, "F_s >= F_c"),
    (lambda: LuGre(stribeck_velocity=math.inf), "stribeck_velocity", math.inf, "finite"),
    (lambda: InertiaBox(J_d_star=(9.8e-4, 4.0e-4)), "J_d_star", (9.8e-4, 4.0e-4), "low <= high"),
    (lambda: InertiaBox(J_l=(0.0, 8.5e-3)), "J_l[0]", 0.0, "> 0"),
    (lambda: InertiaBox(J_l=(6.5e-3,)), "J_l", (6.5e-3,), "a pair"),
    (lambda: InertiaCase("nominal", 0.0, 6.5e-3), "J_d_star", 0.0, "> 0"),
    (lambda: InertiaCase("nominal", 4e-4, -6.5e-3), "J_l", -6.5e-3, "> 0"),
    (lambda: Scenario(control_period=1.5e-3, physics_timestep=1e-3), "control_period", 1.5e-3,
     "multiple of physics_timestep"),
    (lambda: Scenario(control_period=1e-3, physics_timestep=2e-3), "control_period", 1e-3,
     "multiple of physics_timestep"),
    (lambda: Scenario(physics_timestep=0.0), "physics_timestep", 0.0, "> 0"),
    (lambda: Scenario(duration=-1.0), "duration", -1.0, "> 0"),
    (lambda: Scenario(reference=math.nan), "reference", math.nan, "finite"),
    (lambda: Scenario(name=""), "name", "", "non-empty"),
    (lambda: Scenario(box=InertiaBox(J_d_star=(1e-5, 9.8e-4))), "box.J_d_star", (1e-5, 9.8e-4),
     "J_p/g_di^2"),
    (lambda: ReducedOptions(lugre="quadratic"), "lugre", "quadratic", "nonlinear, linear, off"),
    (lambda: Effects(lugre=1), "lugre", 1, "true or false"),
]


@pytest.mark.parametrize("make, name, value, expected", PYTHON_CASES,
                         ids=[f"{c[1]}={c[2]!r}" for c in PYTHON_CASES])
def test_invalid_parameter_from_python(make, name, value, expected):
    with pytest.raises(ParameterError) as info:
        make()
    _assert_names(info.value, name, value, expected)


# --- from TOML: dotted paths -------------------------------------------------------------

TOML_CASES = [
    ("[plant]\nK_L = -8.45\n", "plant.K_L", -8.45, "> 0"),
    ("[plant]\nK_L = nan\n", "plant.K_L", math.nan, "finite"),
    ("[plant]\nK_L = inf\n", "plant.K_L", math.inf, "finite"),
    ("[plant]\nK_L = 1" + "0" * 400 + "\n", "plant.K_L", int("1" + "0" * 400), "finite"),
    ("[plant]\nK_L = \"stiff\"\n", "plant.K_L", "stiff", "a number"),
    ("[plant]\nbacklash = -0.01\n", "plant.backlash", -0.01, ">= 0"),
    ("[plant]\nJ_idler_top = 0\n", "plant.J_idler_top", 0.0, "> 0"),
    ("[plant.transmission]\nteeth_load = 0\n", "plant.transmission.teeth_load", 0, "teeth > 0"),
    ("[plant.transmission]\nteeth_load = 72.5\n", "plant.transmission.teeth_load", 72.5, "type int"),
    ("[plant.lugre_drive]\nsigma0 = 0.0\n", "plant.lugre_drive.sigma0", 0.0, "> 0"),
    ("[plant.lugre_load]\nstatic = 0.01\n", "plant.lugre_load.static", 0.01, "F_s >= F_c"),
    ("[box]\nJ_d_star = [9.8e-4, 4.0e-4]\n", "box.J_d_star", (9.8e-4, 4.0e-4), "low <= high"),
    ("[box]\nJ_l = [-6.5e-3, 8.5e-3]\n", "box.J_l[0]", -6.5e-3, "> 0"),
    ("[box]\nJ_l = [6.5e-3, 7e-3, 8.5e-3]\n", "box.J_l", [6.5e-3, 7e-3, 8.5e-3], "2 values"),
    ("[box]\nJ_d_star = [1e-6, 9.8e-4]\n", "box.J_d_star", (1e-6, 9.8e-4), "J_p/g_di^2"),
    ("control_period = 1.5e-4\n", "control_period", 1.5e-4, "multiple of physics_timestep"),
    ("duration = 0\n", "duration", 0.0, "> 0"),
    ("[effects]\nlugre = \"yes\"\n", "effects.lugre", "yes", "bool"),
    ("[reduced]\nlugre = \"quadratic\"\n", "reduced.lugre", "quadratic", "nonlinear, linear, off"),
    ("K_L = 8.45\n", "K_L", 8.45, "one of the keys"),
    ("[plant]\nstiffness = 8.45\n", "plant.stiffness", 8.45, "one of the keys"),
    ("[plant.lugre_drive]\nsigma_0 = 10.0\n", "plant.lugre_drive.sigma_0", 10.0, "sigma0"),
    ("plant = 3\n", "plant", 3, "a table"),
    # sections whose settings name their own fields in full: the section named once, not twice
    ("[comparison]\nreproduce_designs = \"Matched\"\n", "comparison.reproduce_designs", "Matched", "matched, hand"),
    ("[comparison]\nfront_points = 1\n", "comparison.front_points", 1, "whole number in 2..64"),
    ("[calibration]\nbound_factor = 0.5\n", "calibration.bound_factor", 0.5, "> 1"),
    ("[excitation]\nramp_fraction = 2.0\n", "excitation.ramp_fraction", 2.0, "(0, 1)"),
]


@pytest.mark.parametrize("text, name, value, expected", TOML_CASES,
                         ids=[c[1] + "-" + str(i) for i, c in enumerate(TOML_CASES)])
def test_invalid_parameter_from_toml(tmp_path, text, name, value, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    _assert_names(info.value, name, value, expected)


def test_unreadable_scenario_files_are_parameter_errors(tmp_path):
    (tmp_path / "broken.toml").write_text("[plant\nK_L = 1\n")
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00")
    for path, expected in ((tmp_path / "missing.toml", "existing TOML file"),
                           (tmp_path / "broken.toml", "valid TOML"),
                           (tmp_path / "binary.toml", "valid TOML"),
                           (tmp_path, "readable TOML file")):
        with pytest.raises(ParameterError) as info:
            load_scenario(path)
        _assert_names(info.value, "scenario", str(path), expected)


# --- round trip --------------------------------------------------------------------------

def test_default_scenario_round_trips(tmp_path):
    path = tmp_path / "paper.toml"
    save_scenario(Scenario(), path)
    assert load_scenario(path) == Scenario()
    assert [p.name for p in tmp_path.iterdir()] == ["paper.toml"]  # no temporary left behind


def _all_keys(obj, prefix=""):
    keys = set()
    for f in dataclasses.fields(obj):
        if f.metadata.get("toml", True) is False:  # a Python-only field (DesignSpec.registered)
            continue
        value = getattr(obj, f.name)
        keys.add(prefix + f.name)
        if dataclasses.is_dataclass(value):
            keys |= _all_keys(value, prefix + f.name + ".")
    return keys


def _toml_keys(table, prefix=""):
    keys = set()
    for k, v in table.items():
        keys.add(prefix + k)
        if isinstance(v, dict):
            keys |= _toml_keys(v, prefix + k + ".")
    return keys


def test_saved_scenario_has_every_field_resolved(tmp_path):
    path = tmp_path / "s.toml"
    save_scenario(Scenario(), path)
    with path.open("rb") as fh:
        data = tomllib.load(fh)
    assert _toml_keys(data) == _all_keys(Scenario())
    assert data["plant"]["K_L"] == 8.45 and data["reduced"]["lugre"] == "nonlinear"
    assert data["box"]["J_d_star"] == [4.0e-4, 9.8e-4]


positive = st.floats(1e-3, 1e3, allow_nan=False)
scenarios = st.builds(
    lambda name, K_L, alpha, sigma0, n, teeth, j_lo, j_span, ref, dur, k, effects, dz, mode: Scenario(
        name=name,
        plant=PlantParams(K_L=K_L, backlash=alpha, transmission=Transmission(teeth_load=teeth),
                          lugre_drive=LuGre(sigma0=sigma0, stribeck_exponent=n)),
        box=InertiaBox(J_d_star=(j_lo, j_lo + j_span), J_l=(6.5e-3, 8.5e-3)),
        reference=ref, duration=dur, control_period=2 * k * 1e-4, physics_timestep=1e-4,  # the 2e-4 MC step too
        effects=Effects(**dict(zip(Effects.__dataclass_fields__, effects))),
        reduced=ReducedOptions(dead_zone=dz, lugre=mode)),
    name=st.text("abcxyzABC019-_. é\"'\\ü€", min_size=1, max_size=12),
    K_L=positive, alpha=st.floats(0.0, 0.5), sigma0=positive, n=st.sampled_from((1.0, 2.0)),
    teeth=st.integers(1, 500), j_lo=st.floats(1e-4, 1e-3), j_span=st.floats(0.0, 1e-3),
    ref=st.floats(-10.0, 10.0).filter(lambda r: r != 0.0), dur=st.floats(0.01, 100.0),
    k=st.integers(1, 50), effects=st.lists(st.booleans(), min_size=8, max_size=8),
    dz=st.booleans(), mode=st.sampled_from(list(LuGreMode)),
)


@settings(max_examples=50)
@given(scenario=scenarios)
def test_any_scenario_round_trips(tmp_path_factory, scenario):
    path = tmp_path_factory.mktemp("roundtrip") / "scenario.toml"
    save_scenario(scenario, path)
    loaded = load_scenario(path)
    assert loaded == scenario
    assert scenario_from_dict(scenario_to_dict(scenario)) == scenario


def test_saving_replaces_an_existing_file(tmp_path):
    path = tmp_path / "s.toml"
    save_scenario(Scenario(name="first"), path)
    save_scenario(Scenario(name="second", duration=2.0), path)
    assert load_scenario(path) == Scenario(name="second", duration=2.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_missing_keys_take_their_defaults(tmp_path):
    path = tmp_path / "partial.toml"
    path.write_text('name = "stiff"\n[plant]\nK_L = 20.0\n[plant.lugre_load]\nsigma0 = 80.0\n')
    s = load_scenario(path)
    expected = Scenario(name="stiff", plant=PlantParams(
        K_L=20.0, lugre_load=dataclasses.replace(PlantParams().lugre_load, sigma0=80.0)))
    assert s == expected


def test_control_substeps_are_exact():
    assert Scenario().control_substeps == 10
    assert Scenario(control_period=3e-3, physics_timestep=1e-4).control_substeps == 30
    assert Scenario(control_period=1e-3, physics_timestep=1e-3).control_substeps == 1


def test_effects_none_switches_every_effect_off():
    off = Effects.none()
    assert not any(getattr(off, f) for f in Effects.__dataclass_fields__)
    assert all(getattr(Effects(), f) for f in Effects.__dataclass_fields__)


# --- the nominal values and their metadata -----------------------------------------------

def test_nominal_values_are_the_design_table():
    p, t = PlantParams(), Transmission()
    teeth = (t.teeth_drive_pinion, t.teeth_idler_bottom, t.teeth_idler_top, t.teeth_load)
    assert teeth == (12, 24, 36, 72)
    assert (t.g_di, t.g_il, t.g_dl) == (2.0, 2.0, 4.0)
    assert p.J_idler == pytest.approx(8e-6 + 3.8e-5 + 3.1e-5, rel=1e-15)
    assert p.J_idler_reflected == pytest.approx(7.7e-5 / 4, rel=1e-15)  # corrected eq. 6: J_p / g_di^2
    assert (p.K_L, p.c_belt, p.c_d, p.c_l, p.backlash) == (8.45, 0.017, 0.004, 0.05, 0.021)
    assert (p.mean_speed_drive, p.mean_speed_load) == (0.1012, 0.16548)
    assert (p.torque_limit, p.encoder_counts) == (0.5, 16000)
    assert p.encoder_resolution == pytest.approx(2 * math.pi / 16000, rel=1e-15)
    assert InertiaBox().J_d_star == (4.0e-4, 9.8e-4) and InertiaBox().J_l == (6.5e-3, 8.5e-3)
    s = Scenario()
    assert (s.reference, s.control_period) == (math.pi / 2, 1e-3)


def _documented_classes():
    return (Transmission, LuGre, PlantParams, InertiaBox)


def test_every_parameter_has_unit_source_and_doc():
    for cls in _documented_classes():
        for f in dataclasses.fields(cls):
            if dataclasses.is_dataclass(f.type) or f.name in ("transmission", "lugre_drive", "lugre_load"):
                continue
            for key in ("unit", "source", "doc"):
                assert f.metadata.get(key), f"{cls.__name__}.{f.name} lacks {key}"
            source = f.metadata["source"]
            assert any(s in source for s in ("paper", "ECP", "assumed")), f"{cls.__name__}.{f.name}: {source}"


def _fmt(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def parameter_table() -> str:
    """The markdown parameter table of docs/model.md, generated from the dataclass metadata."""
    rows = ["| TOML key | value | unit | source | meaning |", "|---|---|---|---|---|"]
    plant = PlantParams()
    groups = (("plant.transmission", plant.transmission), ("plant", plant),
              ("plant.lugre_drive", plant.lugre_drive), ("plant.lugre_load", plant.lugre_load),
              ("box", InertiaBox()))
    for prefix, obj in groups:
        for f in dataclasses.fields(obj):
            if not f.metadata:
                continue
            m = {k: v.replace("|", "\\|") for k, v in f.metadata.items()}  # a pipe would split the cell
            rows.append(f"| `{prefix}.{f.name}` | {_fmt(getattr(obj, f.name))} | {m['unit']} "
                        f"| {m['source']} | {m['doc']} |")
    return "\n".join(rows)


def test_docs_parameter_table_matches_the_code():
    """docs/model.md carries the generated table verbatim: one source of truth for the numbers."""
    text = DOCS.read_text(encoding="utf-8")
    begin, end = text.index(TABLE_BEGIN), text.index(TABLE_END)
    assert text[begin + len(TABLE_BEGIN):end].strip() == parameter_table()


def write_parameter_table() -> None:
    """Rewrite the table in docs/model.md from the code (``python tests/scenario/test_scenario.py``)."""
    text = DOCS.read_text(encoding="utf-8")
    begin = text.index(TABLE_BEGIN) + len(TABLE_BEGIN)
    end = text.index(TABLE_END)
    DOCS.write_text(text[:begin] + "\n" + parameter_table() + "\n" + text[end:], encoding="utf-8")


if __name__ == "__main__":
    write_parameter_table()


def test_comparison_synthesis_setting_is_checked():
    from twin.scenario.comparison_settings import ComparisonSettings

    assert ComparisonSettings().synthesis == "refined"  # the default: the comparison runs on the refined designs
    assert ComparisonSettings(synthesis="lmi").synthesis == "lmi"
    with pytest.raises(ParameterError, match="comparison.synthesis"):
        ComparisonSettings(synthesis="best")
    assert ComparisonSettings().baselines is True  # the PID baseline is matched beside the paper's designs
    for bad in ("yes", 1):
        with pytest.raises(ParameterError, match="comparison.baselines"):
            ComparisonSettings(baselines=bad)
