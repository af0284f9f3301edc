"""PlantBuilder: collect components and connections, then build a frozen Plant.

The builder is single-use (as Drake's ``DiagramBuilder``): :meth:`PlantBuilder.build`
checks the topology, hands it to a :class:`~ptctrl.plant.plant.Plant` and refuses any
further change.
"""

from __future__ import annotations

from typing import TypeVar

from ptctrl.errors import AssemblyError
from ptctrl.plant.assembly import Topology
from ptctrl.plant.component import Component
from ptctrl.plant.connectors import Flange, Port, RealInput, RealOutput, TFlange
from ptctrl.plant.plant import Plant

__all__ = ["PlantBuilder"]

C = TypeVar("C", bound=Component)


class PlantBuilder:
    """Assemble components joined at flanges into a :class:`Plant`.

    Examples
    --------
    >>> from ptctrl.plant import PlantBuilder
    >>> from ptctrl.plant.library import Inertia, SpringDamper
    >>> b = PlantBuilder()
    >>> j1, j2 = b.add(Inertia("J1")), b.add(Inertia("J2"))
    >>> shaft = b.add(SpringDamper("shaft"))
    >>> b.connect(j1.flange_b, shaft.flange_a)
    >>> b.connect(shaft.flange_b, j2.flange_a)
    >>> plant = b.build()
    >>> plant.dae().x_names
    ('J1.w', 'J2.w', 'shaft.phi_rel')
    """

    def __init__(self) -> None:
        self._components: dict[str, Component] = {}
        self._parent: dict[int, Port] = {}
        self._ports: dict[int, Port] = {}
        self._signal_links: list[tuple[RealOutput, RealInput]] = []
        self._built = False

    def add(self, component: C) -> C:
        """Add ``component`` and return it (for ``j = b.add(Inertia("J"))``)."""
        self._check_open()
        if not isinstance(component, Component):
            raise AssemblyError(f"{component!r} is not a Component")
        if component.name in self._components:
            raise AssemblyError(f"two components are named '{component.name}'")
        self._components[component.name] = component
        return component

    def connect(self, a: Port, b: Port) -> None:
        """Join two flanges (acausal) or feed a real output into a real input."""
        self._check_open()
        for port in (a, b):
            if not isinstance(port, Port):
                raise AssemblyError(f"connect() expects ports, got {port!r}")
            if self._components.get(port.owner.name) is not port.owner:
                raise AssemblyError(f"{port.path}: component '{port.owner.name}' was not added")
        if isinstance(a, RealInput) and isinstance(b, RealOutput):
            a, b = b, a
        if isinstance(a, RealOutput) and isinstance(b, RealInput):
            if any(inp is b for _, inp in self._signal_links):
                raise AssemblyError(f"{b.path} is fed by two outputs")
            self._signal_links.append((a, b))
            return
        for kind in (Flange, TFlange):
            if isinstance(a, kind) and isinstance(b, kind):
                self._union(a, b)
                return
        raise AssemblyError(
            f"cannot connect {a.path} ({type(a).__name__}) to {b.path} ({type(b).__name__})"
        )

    def _find(self, port: Port) -> Port:
        self._ports.setdefault(id(port), port)
        root = self._parent.setdefault(id(port), port)
        while root is not self._parent.setdefault(id(root), root):
            root = self._parent[id(root)]
        return root

    def _union(self, a: Port, b: Port) -> None:
        ra, rb = self._find(a), self._find(b)
        if ra is rb:
            raise AssemblyError(f"{a.path} and {b.path} are already connected")
        self._parent[id(ra)] = rb

    def _check_open(self) -> None:
        if self._built:
            raise AssemblyError("this PlantBuilder has already built its plant; use a new one")

    def build(self) -> Plant:
        """Check the topology and return the frozen :class:`Plant`."""
        self._check_open()
        if not self._components:
            raise AssemblyError("the plant has no components")
        nodes: dict[int, list[Port]] = {}
        for pid, port in self._ports.items():
            nodes.setdefault(id(self._find(port)), []).append(port)
            del pid
        connected = {id(p) for ps in nodes.values() for p in ps}
        for comp in self._components.values():
            for port in comp.ports.values():
                if isinstance(port, Flange | TFlange) and not port.optional:
                    if id(port) not in connected:
                        raise AssemblyError(
                            f"flange {port.path} is not connected (connect it, e.g. to a "
                            "Fixed housing or a load)"
                        )
        fed = {id(inp) for _, inp in self._signal_links}
        inputs = tuple(
            port
            for comp in self._components.values()
            for port in comp.ports.values()
            if isinstance(port, RealInput) and id(port) not in fed
        )
        topology = Topology(
            components=tuple(self._components.values()),
            nodes=tuple(tuple(ps) for ps in nodes.values()),
            signal_links=tuple(self._signal_links),
            inputs=inputs,
        )
        self._built = True
        plant = Plant(topology)
        plant.dae()  # assemble the default mode now, so structural errors surface here
        return plant
