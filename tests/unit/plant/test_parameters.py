"""Parameter files: loading, unit conversion, validation errors naming file and key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ptctrl.errors import ParameterError
from ptctrl.plant import Component, Equations, Parameter, PlantBuilder
from ptctrl.plant.library import Inertia, SpringDamper
from ptctrl.plant.parameters import (
    ParameterSet,
    component_class,
    load_parameters,
    packaged_parameter_file,
    packaged_parameter_files,
    parse_set_option,
    validate_parameter_file,
)


class NeedyInertia(Component):
    """An inertia whose J has no default, to test required parameters."""

    J = Parameter("kg*m^2", default=None, positive=True, doc="moment of inertia")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.w = self.add_state("w", "rad/s", motion=True)

    def equations(self, eq: Equations) -> None:
        eq.rigid(self.flange_a.w, self.w.sym)
        eq.add(self.J * eq.der(self.w.sym) - self.flange_a.tau)


class AngleOffset(Component):
    """A component with an angle parameter, for unit conversion tests."""

    alpha = Parameter("rad", default=0.0, lower=-math.pi, upper=math.pi, doc="angle")

    def __init__(self, name: str) -> None:
        super().__init__(name)


def write(tmp_path: Path, text: str, name: str = "params.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def two_inertia_plant(first: type[Component] = Inertia):
    b = PlantBuilder()
    j1, j2 = b.add(first("J1")), b.add(Inertia("J2"))
    shaft = b.add(SpringDamper("shaft"))
    b.connect(j1.flange_a, shaft.flange_a)
    b.connect(shaft.flange_b, j2.flange_a)
    return b.build()


def assert_names(exc: pytest.ExceptionInfo[ParameterError], *parts: str) -> None:
    message = str(exc.value)
    for part in parts:
        assert part in message, f"{part!r} not in {message!r}"


# -- loading ------------------------------------------------------------------------------
def test_required_default_is_the_declared_value_or_names_the_missing_one():
    assert Inertia.J.required_default() == Inertia.J.default
    assert AngleOffset.alpha.required_default() == 0.0
    with pytest.raises(ParameterError, match=r"parameter 'J' \[kg\*m\^2\] declares no default"):
        NeedyInertia.J.required_default()


def test_load_plain_and_unit_values_with_origin(tmp_path):
    path = write(
        tmp_path,
        'title = "rig"\n[J1]\ncomponent = "Inertia"\nJ = 0.05\n'
        '[shaft]\nc = { value = 500, unit = "N*m/rad" }\nd = 0.5\n',
    )
    p = load_parameters(path)
    assert p.to_dict() == {"J1.J": 0.05, "shaft.c": 500.0, "shaft.d": 0.5}
    assert p.origin["J1.J"] == f"{path} [J1]"
    assert p.origin["shaft.d"] == f"{path} [shaft]"
    assert p.title == "rig"
    assert p.components == {"J1": "Inertia"}
    assert p.units["J1.J"] == "kg*m^2"
    assert p.units["shaft.c"] == "N*m/rad"
    assert "shaft.d" not in p.units  # plain number, class unknown
    assert repr(p) == f"ParameterSet(3 values from {path})"


def test_deg_converts_to_rad(tmp_path):
    path = write(
        tmp_path,
        '[offset]\ncomponent = "AngleOffset"\nalpha = { value = -59.04, unit = "deg" }\n',
    )
    p = load_parameters(path)
    assert p["offset.alpha"] == pytest.approx(-59.04 * math.pi / 180.0, abs=1e-12, rel=0)
    assert p.units["offset.alpha"] == "rad"


def test_deg_converts_without_component_class(tmp_path):
    path = write(tmp_path, '[converter]\nalpha_t = { value = 90, unit = "deg" }\n')
    p = load_parameters(path)
    assert p["converter.alpha_t"] == pytest.approx(math.pi / 2, abs=1e-12, rel=0)
    assert p.units["converter.alpha_t"] == "rad"


def test_packaged_demo_file_loads_and_fits_the_two_inertia_plant():
    path = packaged_parameter_file("two_inertia_demo")
    assert path == packaged_parameter_file("two_inertia_demo.toml")
    assert "two_inertia_demo" in packaged_parameter_files()
    p = validate_parameter_file(path)
    assert set(p) == {"J1.J", "J2.J", "shaft.c", "shaft.d"}
    plant = two_inertia_plant()
    vector = plant.parameter_vector(p, source=str(path))
    assert dict(zip(plant.parameter_names, vector, strict=True)) == p.to_dict()


def test_unknown_packaged_file_lists_available():
    with pytest.raises(ParameterError, match="two_inertia_demo") as exc:
        packaged_parameter_file("no_such_rig")
    assert_names(exc, "no_such_rig")


# -- bad files: every error names the file and the key ---------------------------------------
def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(ParameterError, match="not found") as exc:
        load_parameters(path)
    assert_names(exc, str(path))


def test_malformed_toml_gives_line_and_column(tmp_path):
    path = write(tmp_path, '[J1]\ncomponent = "Inertia"\nJ = = 2\n')
    with pytest.raises(ParameterError, match="malformed TOML") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "line 3")


def test_unknown_parameter_of_known_class_suggests_close_name(tmp_path):
    path = write(tmp_path, '[J1]\ncomponent = "Inertia"\nJJ = 2.0\n')
    with pytest.raises(ParameterError, match="not a parameter of Inertia") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[J1] JJ", "did you mean J?")


def test_nan_value(tmp_path):
    path = write(tmp_path, "[J1]\nJ = nan\n")
    with pytest.raises(ParameterError, match="not finite") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[J1] J")


@pytest.mark.parametrize("literal", ["inf", "-inf", '{ value = inf, unit = "kg*m^2" }'])
def test_inf_value(tmp_path, literal):
    path = write(tmp_path, f'[J1]\ncomponent = "Inertia"\nJ = {literal}\n')
    with pytest.raises(ParameterError, match="not finite") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[J1] J")


def test_negative_inertia_is_out_of_bounds(tmp_path):
    path = write(tmp_path, '[J1]\ncomponent = "Inertia"\nJ = -1\n')
    with pytest.raises(ParameterError, match="must be > 0") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[J1] J", "kg*m^2")


def test_unknown_unit_with_class(tmp_path):
    path = write(
        tmp_path, '[offset]\ncomponent = "AngleOffset"\nalpha = { value = 1, unit = "furlong" }\n'
    )
    with pytest.raises(ParameterError, match="unknown unit 'furlong'") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[offset] alpha")


def test_unknown_unit_without_class(tmp_path):
    path = write(tmp_path, '[converter]\nalpha_t = { value = 1, unit = "furlong" }\n')
    with pytest.raises(ParameterError, match="unknown unit 'furlong'") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[converter] alpha_t")


def test_wrong_dimension_unit(tmp_path):
    path = write(
        tmp_path, '[offset]\ncomponent = "AngleOffset"\nalpha = { value = 3, unit = "mm" }\n'
    )
    with pytest.raises(
        ParameterError, match="'mm' converts to 'm', not to the declared 'rad'"
    ) as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[offset] alpha")


def test_unknown_component_class_lists_known(tmp_path):
    path = write(tmp_path, '[J1]\ncomponent = "Inertiaa"\nJ = 1\n')
    with pytest.raises(ParameterError, match="unknown component class 'Inertiaa'") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "[J1] component", "did you mean Inertia", "SpringDamper")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ('[J1]\nJ = "heavy"\n', "is not a number"),
        ("[J1]\nJ = true\n", "is not a number"),
        ("[J1]\nJ = [1.0, 2.0]\n", "is not a number"),
        ("[J1]\nJ = { value = 1.0 }\n", "expected { value"),
        ('[J1]\nJ = { value = 1.0, unit = "kg*m^2", note = "x" }\n', "unexpected: note"),
        ('[J1]\nJ = { value = "1", unit = "kg*m^2" }\n', "is not a number"),
        ("[J1]\nJ = { value = 1.0, unit = 3 }\n", "is not a string"),
        ("[J1]\ncomponent = 3\nJ = 1.0\n", "component class name string"),
    ],
)
def test_bad_value_shapes(tmp_path, text, reason):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError, match="J1") as exc:
        load_parameters(path)
    assert_names(exc, str(path), reason)


def test_top_level_number_is_rejected(tmp_path):
    path = write(tmp_path, "J = 1.0\n")
    with pytest.raises(ParameterError, match="belong in a") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "'J'")


def test_invalid_instance_name(tmp_path):
    path = write(tmp_path, '["my shaft"]\nc = 1.0\n')
    with pytest.raises(ParameterError, match="not a valid component instance name") as exc:
        load_parameters(path)
    assert_names(exc, str(path), "my shaft")


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('title = "Drehmomentwandler Ü"\n'.encode("latin-1"))
    with pytest.raises(ParameterError, match="not UTF-8") as exc:
        load_parameters(path)
    assert_names(exc, str(path))


# -- against a plant ------------------------------------------------------------------------------
def test_plant_rejects_unknown_parameter_naming_the_source(tmp_path):
    path = write(tmp_path, "[J1]\nK = 1.0\n")  # no class: only the plant can tell
    p = load_parameters(path)
    with pytest.raises(ParameterError, match=r"unknown parameter 'J1.K'") as exc:
        two_inertia_plant().parameter_vector(p, source=str(path))
    assert_names(exc, str(path), "did you mean J1.J?")


def test_plant_unknown_parameter_names_the_file_from_the_set(tmp_path):
    path = write(tmp_path, "[J2]\nK = 1.0\n")
    with pytest.raises(ParameterError, match=r"unknown parameter 'J2.K'") as exc:
        two_inertia_plant().parameter_vector(load_parameters(path))
    assert_names(exc, str(path))


def test_plant_bounds_error_names_the_file_and_table_from_the_set(tmp_path):
    path = write(tmp_path, "[J1]\nJ = -1.0\n")  # no class: only the plant can tell
    with pytest.raises(ParameterError, match="must be > 0") as exc:
        two_inertia_plant().parameter_vector(load_parameters(path))
    assert_names(exc, f"{path} [J1]", "J1.J")


def test_plant_rejects_missing_required_value(tmp_path):
    path = write(tmp_path, "[J2]\nJ = 0.2\n")
    plant = two_inertia_plant(NeedyInertia)
    with pytest.raises(ParameterError, match=r"missing parameter 'J1.J' \[kg\*m\^2\]") as exc:
        plant.parameter_vector(load_parameters(path), source=str(path))
    assert_names(exc, str(path))
    values = load_parameters(path).with_overrides({"J1.J": 0.05})
    assert list(plant.parameter_vector(values)) == [0.05, 0.2, 1e4, 0.0]


# -- the set's methods ----------------------------------------------------------------------
def test_with_overrides_is_a_new_set_and_checks_declarations(tmp_path):
    path = write(tmp_path, '[J1]\ncomponent = "Inertia"\nJ = 0.05\n')
    p = load_parameters(path)
    q = p.with_overrides({"J1.J": 0.1, "J2.J": 0.3}, source="--set")
    assert p["J1.J"] == 0.05
    assert q["J1.J"] == 0.1
    assert q.origin == {"J1.J": "--set", "J2.J": "--set"}
    with pytest.raises(ParameterError, match="must be > 0") as exc:
        p.with_overrides({"J1.J": -2.0}, source="--set")
    assert_names(exc, "--set", "J1.J")
    with pytest.raises(ParameterError, match="not a parameter of Inertia"):
        p.with_overrides({"J1.K": 1.0})
    with pytest.raises(ParameterError, match="not a parameter path"):
        p.with_overrides({"J1": 1.0})
    with pytest.raises(ParameterError, match="not finite"):
        p.with_overrides({"J2.J": math.nan})


def test_set_is_immutable():
    p = ParameterSet({"J1.J": 1.0})
    with pytest.raises(TypeError):
        p["J1.J"] = 2.0  # type: ignore[index]
    p.origin["J1.J"] = "tampered"
    assert p.origin["J1.J"] == "override"
    with pytest.raises(KeyError, match=r"did you mean J1.J"):
        p["J1.j"]


def test_merged_and_diff():
    a = ParameterSet({"J1.J": 1.0, "J2.J": 2.0}, source="a.toml", components={"J1": "Inertia"})
    b = ParameterSet({"J2.J": 3.0, "shaft.c": 5.0}, source="b.toml")
    m = a.merged(b)
    assert m.to_dict() == {"J1.J": 1.0, "J2.J": 3.0, "shaft.c": 5.0}
    assert m.origin == {"J1.J": "a.toml", "J2.J": "b.toml", "shaft.c": "b.toml"}
    assert m.components == {"J1": "Inertia"}
    assert a.diff(m) == {"J2.J": (2.0, 3.0), "shaft.c": (None, 5.0)}
    assert a.diff(a) == {}
    clash = ParameterSet({"J1.c": 1.0}, components={"J1": "SpringDamper"})
    with pytest.raises(ParameterError, match="instance 'J1' is a Inertia"):
        a.merged(clash)


def test_to_toml_round_trips(tmp_path):
    original = load_parameters(packaged_parameter_file("two_inertia_demo"))
    odd = original.with_overrides({"J1.J": 1e-5 / 3, "extra.value": -1.5e300})
    path = write(tmp_path, odd.to_toml(), "round.toml")
    back = load_parameters(path)
    assert back.to_dict() == odd.to_dict()
    assert back.components == odd.components
    assert back.title == original.title


def test_parse_set_option():
    assert parse_set_option("J1.J=0.2") == ("J1.J", 0.2)
    assert parse_set_option(" shaft.c = 1e3 ") == ("shaft.c", 1000.0)
    for bad, reason in [
        ("J1.J", "expected KEY=VALUE"),
        ("J1.J=heavy", "not a number"),
        ("J1.J=nan", "not finite"),
        ("J1=2", "not a parameter path"),
    ]:
        with pytest.raises(ParameterError, match=reason) as exc:
            parse_set_option(bad)
        assert_names(exc, repr(bad))


def test_component_class_lookup():
    assert component_class("Inertia") is Inertia
    assert component_class("NeedyInertia") is NeedyInertia  # user classes are found
    assert component_class(f"{Inertia.__module__}.Inertia") is Inertia
    with pytest.raises(ParameterError, match=r"known: .*Inertia"):
        component_class("Flywheel")


def test_ambiguous_component_class_asks_for_qualified_name():
    first = type("TwinPart", (Component,), {"__module__": "first_lib"})
    second = type("TwinPart", (Component,), {"__module__": "second_lib"})
    with pytest.raises(ParameterError, match="ambiguous") as exc:
        component_class("TwinPart")
    assert_names(exc, "first_lib.TwinPart", "second_lib.TwinPart", "qualified name")
    assert component_class("first_lib.TwinPart") is first
    assert component_class("second_lib.TwinPart") is second
