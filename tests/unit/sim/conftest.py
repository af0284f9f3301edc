"""Shared rigs of the simulator tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.library import Inertia, SpringDamper, TorqueSource


def _build_two_mass_shaft(damping: float = 0.0) -> tuple[Plant, dict[str, float]]:
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, j2, shaft = b.add(Inertia("J1")), b.add(Inertia("J2")), b.add(SpringDamper("shaft"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, j2.flange_a)
    params = {"J1.J": 0.5, "J2.J": 2.0, "shaft.c": 1000.0, "shaft.d": damping}
    return b.build(), params


@pytest.fixture
def two_mass_shaft() -> Callable[..., tuple[Plant, dict[str, float]]]:
    """``two_mass_shaft(damping=0.0) -> (plant, params)``: a torque source on J1 = 0.5,
    a shaft (c = 1000 N·m/rad, damping ``damping`` N·m·s/rad) to J2 = 2.0 kg·m²."""
    return _build_two_mass_shaft
