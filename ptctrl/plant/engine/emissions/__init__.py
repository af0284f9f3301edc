"""Burned-gas emissions of the SI engine (thesis §4.1.4, corrected per the notes).

* :mod:`~ptctrl.plant.engine.emissions.thermo_data` — NASA-7 data (GRI-Mech 3.0) of the
  eleven species.
* :mod:`~ptctrl.plant.engine.emissions.equilibrium` — 11-species equilibrium of
  iso-octane–air products at ``(T, p, Φ)`` (eqs. 4.35–4.38) as an explicit, differentiable
  CasADi Function and a numpy wrapper.
* :mod:`~ptctrl.plant.engine.emissions.kinetics` — Zeldovich NO (4.39) and CO (4.40)
  rates of the burned zone, engine-out ppm and specific emissions (4.54/4.55).

The command ``ptctrl engine equilibrium`` (in :mod:`ptctrl.cli.engine`) prints the
equilibrium at one state.

Units are SI (K, Pa, m³, mol, s) except concentrations [mol/cm³] and g/kWh.
"""

from ptctrl.plant.engine.emissions.equilibrium import (
    EquilibriumError,
    build_equilibrium_function,
    concentrations,
    equilibrium_composition,
    equilibrium_constants,
    equilibrium_details,
    equilibrium_dict,
    equilibrium_mole_fractions,
    equilibrium_mole_fractions_implicit,
    species_index,
)
from ptctrl.plant.engine.emissions.kinetics import (
    build_emission_rates,
    co_oxidation_rate,
    co_rate_from_equilibrium,
    emission_rates,
    engine_out_ppm,
    mass_fraction,
    mass_fractions,
    mixture_molar_mass,
    no_formation_rate,
    no_rate_from_equilibrium,
    specific_emission,
)
from ptctrl.plant.engine.emissions.thermo_data import SPECIES

__all__ = [
    "SPECIES",
    "EquilibriumError",
    "build_emission_rates",
    "build_equilibrium_function",
    "co_oxidation_rate",
    "co_rate_from_equilibrium",
    "concentrations",
    "emission_rates",
    "engine_out_ppm",
    "equilibrium_composition",
    "equilibrium_constants",
    "equilibrium_details",
    "equilibrium_dict",
    "equilibrium_mole_fractions",
    "equilibrium_mole_fractions_implicit",
    "mass_fraction",
    "mass_fractions",
    "mixture_molar_mass",
    "no_formation_rate",
    "no_rate_from_equilibrium",
    "species_index",
    "specific_emission",
]
