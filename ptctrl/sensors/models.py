"""Sensor models: what an ECU/TCU reads of the plant, sample by sample.

Every channel turns one true plant signal into the value the control unit's software
task sees: sampled every ``period`` (zero-order hold in between), with white Gaussian
noise of standard deviation ``noise`` (seeded: the same seed gives the same numbers),
quantised to ``resolution`` and available ``delay`` after it was taken (transport and
processing: CAN frames, filters, task scheduling). The engine speed instead comes from
the crank trigger wheel (:class:`CrankToothSensor`): tooth edges are timestamped by a
capture timer (its resolution and jitter) and the speed is the angle of the last
``average_teeth`` tooth positions over their time, so the firing ripple of the
crank-angle engine shows up in the per-tooth speed and is averaged over a segment in the
ECU's engine speed, as in production engine management.

The sensors sample the plant every :attr:`SensorSet.base_dt` (the closed loop stops the
integrator there, :func:`ptctrl.sim.simulate_closed_loop` with ``sensors=``); the crank
angle between two such samples is the trapezoid of the speed, i.e. the speed is taken
linear over one base step: per-tooth timing resolves the speed only as finely as the
base step samples it (see ``crank_trace_period``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ptctrl.controllers.drivability import calibration_values
from ptctrl.errors import ParameterError
from ptctrl.plant import Parameter

__all__ = [
    "CHANNELS",
    "ECU_SIGNALS",
    "CrankToothSensor",
    "SampledSensor",
    "SensorSet",
]

#: Channel name -> (true plant signal it measures, signal path it provides, SI unit).
#: ``vehicle_speed`` is the ABS unit's reference speed from the undriven (rear) wheels:
#: they carry no traction force, so they roll at the vehicle's speed (their braking slip
#: is ignored); the plant models only the driven wheel, so the channel reads the
#: vehicle's speed. ``wheel_speed`` is the driven wheel's sensor: its traction slip
#: (1–2 % at part load on this tire model) moves with the tractive force, which is why
#: the reference speed does not come from it.
CHANNELS: dict[str, tuple[str, str, str]] = {
    "engine_speed": ("engine.w", "engine.w", "rad/s"),
    "turbine_speed": ("converter.w_t", "converter.w_t", "rad/s"),
    "output_speed": ("output_shaft.w", "output_shaft.w", "rad/s"),
    "wheel_speed": ("wheel.w", "wheel.w", "rad/s"),
    "vehicle_speed": ("vehicle.v", "vehicle.v", "m/s"),
    "throttle_position": ("engine.throttle", "engine.throttle", "1"),
    "brake_pedal": ("brake.command", "brake.command", "1"),
    "manifold_pressure": ("engine.p_m", "engine.p_m", "Pa"),
    "intake_temperature": ("engine.T_m", "engine.T_m", "K"),
}

#: Signals of the control unit's own software that the plant happens to model inside
#: the engine: the idle-speed controller's integrator and the MBT spark map's output.
#: They are forwarded exactly (an ECU knows its own states); nothing else is.
ECU_SIGNALS = ("engine.idle_integral", "engine.spark_mbt")


def _declarations() -> dict[str, Parameter]:
    d: dict[str, Parameter] = {
        "seed": Parameter("1", None, lower=0.0, doc="seed of the noise generators"),
        "crank_teeth": Parameter("1", None, lower=2.0, doc="tooth positions per revolution"),
        "crank_missing": Parameter("1", None, lower=0.0, doc="missing teeth (sync gap)"),
        "crank_timer_resolution": Parameter("s", None, positive=True, doc="capture timer tick"),
        "crank_jitter": Parameter("s", None, lower=0.0, doc="edge timing noise std"),
        "crank_average_teeth": Parameter("1", None, lower=1.0, doc="positions per speed"),
        "crank_trace_period": Parameter("s", None, positive=True, doc="crank trace sampling"),
    }
    for name, (_, _, unit) in CHANNELS.items():
        d[f"{name}_period"] = Parameter("s", None, positive=True, doc=f"{name} sample period")
        d[f"{name}_delay"] = Parameter("s", None, lower=0.0, doc=f"{name} delay")
        if name != "engine_speed":  # the crank sensor's are its timer's
            d[f"{name}_resolution"] = Parameter(unit, None, lower=0.0, doc=f"{name} quantum")
            d[f"{name}_noise"] = Parameter(unit, None, lower=0.0, doc=f"{name} noise std")
    return d


_DECLARATIONS = _declarations()


def _integer(values: Mapping[str, float], key: str) -> int:
    value = values[key]
    if value != int(value):
        raise ParameterError(f"sensors.{key} = {value!r}: expected a whole number")
    return int(value)


@dataclass
class SampledSensor:
    """One sampled, noisy, quantised, delayed channel.

    Parameters
    ----------
    name
        Channel name (:data:`CHANNELS`).
    period
        Sample period [s].
    resolution
        Quantum of the reading [signal unit]; 0: none.
    noise
        Standard deviation of the white noise added before quantisation [signal unit].
    delay
        Time from sampling to availability [s].
    seed
        Seed of the noise (the generator is re-seeded by :meth:`reset`).
    scale
        Factor from the true signal to the measured quantity [1].
    """

    name: str
    period: float
    resolution: float = 0.0
    noise: float = 0.0
    delay: float = 0.0
    seed: int | tuple[int, ...] = 0
    scale: float = 1.0
    _rng: np.random.Generator = field(init=False, repr=False)
    _queue: deque[tuple[float, float]] = field(init=False, repr=False)
    _next: float = field(init=False, repr=False)
    _value: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.reset(0.0)

    @property
    def std(self) -> float:
        """Effective standard deviation of a reading [signal unit] (noise and the
        uniform quantisation error ``q/√12``)."""
        return math.sqrt(self.noise**2 + self.resolution**2 / 12.0)

    def reset(self, t0: float) -> None:
        """Forget the past; re-seed the noise."""
        self._rng = np.random.default_rng(self.seed)
        self._queue = deque()
        self._next = t0
        self._value = math.nan

    def quantise(self, value: float) -> float:
        """``value`` rounded to the resolution."""
        if self.resolution > 0.0:
            return round(value / self.resolution) * self.resolution
        return value

    def sample(self, t: float, true_value: float) -> None:
        """Offer the true signal at ``t`` [s]; taken if a sample is due."""
        if t + 1e-9 < self._next:
            return
        self._next += self.period * max(1, math.floor((t - self._next) / self.period + 1e-9) + 1)
        value = self.scale * true_value
        if self.noise > 0.0:
            value += self.noise * float(self._rng.standard_normal())
        reading = self.quantise(value)
        if math.isnan(self._value):
            # the sensor ran before the run (which starts in a steady state): its first
            # reading stands for those taken in the delay before the start
            self._value = reading
        self._queue.append((t + self.delay, reading))

    def read(self, t: float) -> float:
        """The latest reading available at ``t`` (NaN before the first sample)."""
        q = self._queue
        while q and q[0][0] <= t + 1e-9:
            self._value = q.popleft()[1]
        return self._value


@dataclass
class CrankToothSensor:
    """Engine speed from the crank trigger wheel.

    Tooth positions are equally spaced (``teeth`` per revolution) with ``missing`` of them
    left out for the synchronisation gap (60−2 is the common wheel). Each present tooth's
    edge is timestamped by a capture timer of tick ``timer_resolution`` with a timing
    noise ``jitter`` (tooth pitch tolerance, sensor switching jitter). The ECU's engine
    speed is the angle of the last ``average_teeth`` positions over their time (a
    segment: one firing interval averages the firing ripple out); :attr:`tooth_speeds`
    keeps the per-tooth speeds ``(time [s], speed [rad/s])`` of the last four
    revolutions (pitch over edge interval), where the ripple shows.
    The ECU task reads the speed every ``period`` with a further ``delay``.
    """

    period: float
    teeth: int = 60
    missing: int = 2
    timer_resolution: float = 1e-6
    jitter: float = 0.0
    average_teeth: int = 30
    delay: float = 0.0
    seed: int | tuple[int, ...] = 0
    name: str = "engine_speed"
    tooth_speeds: deque[tuple[float, float]] = field(default_factory=deque, repr=False)
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.missing >= self.teeth - 1:
            raise ParameterError(
                f"sensors.crank_missing = {self.missing}: must leave at least two of the "
                f"{self.teeth} crank teeth"
            )
        if self.average_teeth > self.teeth:
            raise ParameterError(
                f"sensors.crank_average_teeth = {self.average_teeth}: at most one "
                f"revolution ({self.teeth} positions)"
            )
        self._reader = SampledSensor(self.name, self.period, delay=self.delay, seed=self.seed)
        self.reset(0.0)

    @property
    def pitch(self) -> float:
        """Angle between two tooth positions [rad]."""
        return 2.0 * math.pi / self.teeth

    @property
    def std(self) -> float:
        """Standard deviation of the segment speed at 2000 rpm [rad/s]: the timing error
        of its two edges (jitter and the timer's uniform error) over the segment time."""
        w = 2000.0 * math.pi / 30.0
        t_seg = self.average_teeth * self.pitch / w
        e = math.sqrt(2.0 * (self.jitter**2 + self.timer_resolution**2 / 12.0))
        return w * e / t_seg

    def reset(self, t0: float) -> None:
        self._rng = np.random.default_rng(self.seed)
        self._reader.reset(t0)
        self._t: float | None = None
        self._w = 0.0
        self._angle = 0.0  # since the start, [rad]
        self._position = 0  # next tooth position (cumulative count)
        self._edges: deque[tuple[int, float]] = deque(maxlen=2 * self.teeth)
        self.tooth_speeds = deque(maxlen=4 * self.teeth)

    def _present(self, position: int) -> bool:
        return position % self.teeth < self.teeth - self.missing

    def sample(self, t: float, w: float) -> None:
        """Advance the crank angle to ``t`` with the true speed ``w`` [rad/s] (linear
        between two calls) and timestamp the edges passed; offer the segment speed."""
        if self._t is None and w > 0.0:
            # the engine turned before the run (which starts in a steady state): the
            # last revolution's edges at the first speed, so the first reading is one
            for position in range(-self.teeth, 1):
                if self._present(position):
                    self._edges.append((position, t + position * self.pitch / w))
        if self._t is not None and t > self._t:
            t_a, w_a = self._t, self._w
            h = t - t_a
            angle_b = self._angle + 0.5 * (w_a + w) * h
            ends = []
            while (self._position + 1) * self.pitch <= angle_b + 1e-12:
                self._position += 1
                if not self._present(self._position):
                    continue
                # time of the edge: solve angle(t) = position · pitch on the linear speed
                d = self._position * self.pitch - self._angle
                acc = (w - w_a) / h
                if abs(acc) * h > 1e-9 * max(abs(w_a), 1.0):
                    disc = max(w_a * w_a + 2.0 * acc * d, 0.0)
                    tau = (math.sqrt(disc) - w_a) / acc
                else:
                    tau = d / max(w_a, 1e-12)
                ends.append((self._position, t_a + min(max(tau, 0.0), h)))
            for position, t_edge in ends:
                stamp = t_edge
                if self.jitter > 0.0:
                    stamp += self.jitter * float(self._rng.standard_normal())
                stamp = round(stamp / self.timer_resolution) * self.timer_resolution
                if self._edges:
                    p0, s0 = self._edges[-1]
                    if stamp > s0:
                        self.tooth_speeds.append(
                            (stamp, (position - p0) * self.pitch / (stamp - s0))
                        )
                self._edges.append((position, stamp))
            self._angle = angle_b
        self._t, self._w = t, w
        self._reader.sample(t, self.segment_speed(t))

    def segment_speed(self, t: float) -> float:
        """Speed over the last ``average_teeth`` positions before ``t`` [rad/s]; 0 when no
        edge came for longer than one segment would take at 100 rpm (stalled)."""
        if len(self._edges) < 2:
            return 0.0
        p1, s1 = self._edges[-1]
        if t - s1 > self.average_teeth * self.pitch / (100.0 * math.pi / 30.0):
            return 0.0
        for p0, s0 in reversed(self._edges):
            if p1 - p0 >= self.average_teeth and s1 > s0:
                return (p1 - p0) * self.pitch / (s1 - s0)
        p0, s0 = self._edges[0]
        return (p1 - p0) * self.pitch / (s1 - s0) if s1 > s0 else 0.0

    def read(self, t: float) -> float:
        return self._reader.read(t)


@dataclass
class SensorSet:
    """The control unit's sensors (the ``sensing`` of :func:`ptctrl.sim.simulate_closed_loop`).

    Attributes
    ----------
    sensors
        Channel name -> sensor.
    base_dt
        Interval [s] at which the plant is sampled for the sensors.
    """

    sensors: dict[str, SampledSensor | CrankToothSensor]
    base_dt: float
    ecu_signals: tuple[str, ...] = ECU_SIGNALS

    @classmethod
    def from_parameters(
        cls, params: Mapping[str, float], *, channels: tuple[str, ...] | None = None
    ) -> SensorSet:
        """The shipped ``[sensors]`` table with the ``sensors.`` overrides of ``params``.

        Parameters
        ----------
        params
            ``sensors.*`` overrides (SI units); other paths are ignored, so a full
            parameter mapping may be passed.
        channels
            Channels to build (default all of :data:`CHANNELS`).

        Raises
        ------
        ParameterError
            An unknown ``sensors.`` key, a value out of bounds or not whole where it must
            be, an unknown channel.
        """
        v = calibration_values("sensors", _DECLARATIONS, params)
        seed = _integer(v, "seed")
        names = tuple(CHANNELS) if channels is None else tuple(channels)
        unknown = [n for n in names if n not in CHANNELS]
        if unknown:
            raise ParameterError(
                f"sensors: unknown channels {unknown}; known: {', '.join(CHANNELS)}"
            )
        sensors: dict[str, SampledSensor | CrankToothSensor] = {}
        for i, name in enumerate(names):
            if name == "engine_speed":
                sensors[name] = CrankToothSensor(
                    period=v["engine_speed_period"],
                    teeth=_integer(v, "crank_teeth"),
                    missing=_integer(v, "crank_missing"),
                    timer_resolution=v["crank_timer_resolution"],
                    jitter=v["crank_jitter"],
                    average_teeth=_integer(v, "crank_average_teeth"),
                    delay=v["engine_speed_delay"],
                    seed=(seed, i),
                )
            else:
                sensors[name] = SampledSensor(
                    name,
                    v[f"{name}_period"],
                    v[f"{name}_resolution"],
                    v[f"{name}_noise"],
                    v[f"{name}_delay"],
                    seed=(seed, i),
                )
        periods = [s.period for s in sensors.values()]
        if "engine_speed" in sensors:
            periods.append(v["crank_trace_period"])
        return cls(sensors, min(periods))

    # -- the closed loop's sensing protocol --------------------------------------------
    @property
    def signals(self) -> tuple[str, ...]:
        """True plant signals the sensors sample (and the ECU signals forwarded)."""
        return tuple(dict.fromkeys([CHANNELS[n][0] for n in self.sensors] + list(self.ecu_signals)))

    @property
    def provides(self) -> tuple[str, ...]:
        """Signal paths a controller can read: the sensed ones and the ECU's own."""
        return (*(CHANNELS[n][1] for n in self.sensors), *self.ecu_signals)

    @property
    def measurement_std(self) -> dict[str, float]:
        """Effective standard deviation of every sensed signal by path [SI]."""
        return {CHANNELS[n][1]: s.std for n, s in self.sensors.items()}

    def reset(self, t0: float) -> None:
        """Forget the past; re-seed every noise generator."""
        for s in self.sensors.values():
            s.reset(t0)
        self._ecu: dict[str, float] = {}

    def sample(self, t: float, values: Mapping[str, float]) -> None:
        """Offer the true signals (by path) at ``t`` [s] to every sensor."""
        for name, s in self.sensors.items():
            s.sample(t, float(values[CHANNELS[name][0]]))
        self._ecu = {n: float(values[n]) for n in self.ecu_signals}

    def read(self, t: float) -> dict[str, float]:
        """What the control unit reads at ``t`` [s], by signal path."""
        out = {CHANNELS[n][1]: s.read(t) for n, s in self.sensors.items()}
        out.update(self._ecu)
        return out
