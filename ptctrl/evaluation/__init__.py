"""Closed-loop evaluation harness: controllers by name, runs on a plant, KPIs and goldens.

The harness sits above the controllers (:mod:`ptctrl.controllers`, :mod:`ptctrl.mpc`) and
uses only their public API: :mod:`~ptctrl.evaluation.registry` builds a controller from a
name and a :class:`~ptctrl.evaluation.registry.ControllerContext`,
:mod:`~ptctrl.evaluation.runner` runs it in closed loop on a named plant,
:mod:`~ptctrl.evaluation.kpi` scores the run, :mod:`~ptctrl.evaluation.goldens` keeps short
runs' KPIs as reference files, :mod:`~ptctrl.evaluation.validation` measures the control
model against the plant and :mod:`~ptctrl.evaluation.benchmarking` times the MPC solvers
on recorded problem instances.
"""
