"""Assembly: rigid groups merge into one state, structural errors name the parts."""

import numpy as np
import pytest

from ptctrl.errors import AssemblyError
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import Fixed, IdealGear, Inertia, SpeedSource, SpringDamper, TorqueSource


def _two_inertias_on_one_node():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, j2 = b.add(Inertia("J1")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, j2.flange_a)
    return b.build()


def test_two_inertias_on_one_node_become_one_state():
    plant = _two_inertias_on_one_node()
    dae = plant.dae()
    assert dae.x_names == ("J1.w",)
    assert dae.is_ode
    p = plant.parameter_vector({"J1.J": 0.3, "J2.J": 0.7})
    xdot = float(dae.f([2.0], [], [5.0], p))
    assert xdot == pytest.approx(5.0 / (0.3 + 0.7), rel=1e-14)
    # the merged speed is reported for both bodies, and the node torque splits by inertia
    sig = dict(
        zip(dae.signal_names, np.array(dae.signals([2.0], [], [5.0], p)).ravel(), strict=True)
    )
    assert sig["J2.w"] == 2.0
    assert sig["J2.flange_a.tau"] == pytest.approx(0.7 * 5.0, rel=1e-14)


def test_gear_reflects_inertia_by_ratio_squared():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, gear, j2 = b.add(Inertia("J1")), b.add(IdealGear("gear")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, gear.flange_a)
    b.connect(gear.flange_b, j2.flange_a)
    plant = b.build()
    p = plant.parameter_vector({"J1.J": 0.2, "J2.J": 3.0, "gear.ratio": 4.0})
    dae = plant.dae()
    assert dae.x_names == ("J1.w",)
    assert float(dae.f([0.0], [], [7.0], p)) == pytest.approx(7.0 / (0.2 + 3.0 / 16), rel=1e-14)
    expand = np.array(dae.expand([8.0], p)).ravel()
    assert expand.tolist() == pytest.approx([8.0, 2.0])


def test_grounded_group_has_no_state_and_carries_reaction():
    b = PlantBuilder()
    src, j, ground = b.add(TorqueSource("T")), b.add(Inertia("J")), b.add(Fixed("housing"))
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, ground.flange)
    plant = b.build()
    dae = plant.dae()
    assert dae.x_names == ()
    sig = dict(
        zip(
            dae.signal_names,
            np.array(dae.signals([], [], [3.0], plant.parameter_vector())).ravel(),
            strict=True,
        )
    )
    assert sig["housing.flange.tau"] == pytest.approx(3.0)
    assert sig["J.w"] == 0.0


def test_unconnected_required_flange_is_named():
    b = PlantBuilder()
    j, shaft = b.add(Inertia("J")), b.add(SpringDamper("shaft"))
    b.connect(j.flange_a, shaft.flange_a)
    with pytest.raises(AssemblyError, match=r"shaft\.flange_b is not connected"):
        b.build()


def test_two_speed_sources_on_one_node_are_over_determined():
    b = PlantBuilder()
    s1, s2, j = b.add(SpeedSource("s1")), b.add(SpeedSource("s2")), b.add(Inertia("J"))
    b.connect(s1.flange, j.flange_a)
    b.connect(s2.flange, j.flange_b)
    with pytest.raises(AssemblyError, match=r"over-determined.*'s1', 's2'"):
        b.build()


def test_two_torque_sources_on_a_massless_node_are_singular():
    b = PlantBuilder()
    t1, t2 = b.add(TorqueSource("t1")), b.add(TorqueSource("t2"))
    b.connect(t1.flange, t2.flange)
    with pytest.raises(
        AssemblyError, match=r"structurally singular.*under-determined.*t1\.flange\.w"
    ):
        b.build()


def test_kinematic_loop_with_parameter_ratios_is_refused():
    b = PlantBuilder()
    j = b.add(Inertia("J"))
    g1, g2 = b.add(IdealGear("g1")), b.add(IdealGear("g2"))
    b.connect(j.flange_a, g1.flange_a)
    b.connect(g1.flange_b, g2.flange_a)
    b.connect(g2.flange_b, j.flange_b)
    with pytest.raises(AssemblyError, match=r"kinematic loop.*g1.*g2|kinematic loop.*g2.*g1"):
        b.build()


def test_component_errors():
    b = PlantBuilder()
    b.add(Inertia("J"))
    with pytest.raises(AssemblyError, match="two components are named 'J'"):
        b.add(Inertia("J"))
    with pytest.raises(AssemblyError, match="not a valid identifier"):
        Inertia("bad name")
    j2 = Inertia("J2")
    with pytest.raises(AssemblyError, match="'J2' was not added"):
        b.connect(j2.flange_a, j2.flange_b)


def test_builder_is_single_use():
    b = PlantBuilder()
    src, j = b.add(TorqueSource("T")), b.add(Inertia("J"))
    b.connect(src.flange, j.flange_a)
    b.build()
    with pytest.raises(AssemblyError, match="already built"):
        b.add(Inertia("K"))


def test_bearing_friction_brakes_the_shaft():
    from ptctrl.plant.library import BearingFriction

    b = PlantBuilder()
    j, bearing = b.add(Inertia("J")), b.add(BearingFriction("bearing"))
    b.connect(j.flange_a, bearing.flange)
    plant = b.build()
    p = plant.parameter_vector({"J.J": 2.0, "bearing.d": 0.5, "bearing.tau_coulomb": 1.0})
    w = 3.0
    expected = -(0.5 * w + 1.0 * np.tanh(w / 0.1)) / 2.0
    assert float(plant.dae().f([w], [], [], p)) == pytest.approx(expected, rel=1e-14)
