"""DriveCycle: a validated speed trace with interpolation, preview and segments."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ptctrl.errors import CycleError

__all__ = ["STANDARD_CYCLES", "DriveCycle", "load_cycle"]

#: Name -> packaged CSV (EPA 40 CFR 86/600, UN GTR 15, UNECE R83/101; 1 Hz, km/h).
STANDARD_CYCLES = {
    "udds": "udds.csv",
    "hwfet": "hwfet.csv",
    "wltc": "wltc_class3b.csv",
    "nedc": "nedc.csv",
}


@dataclass(frozen=True)
class DriveCycle:
    """A speed trace ``v(t)``: strictly increasing times [s], finite speeds >= 0 [m/s].

    Speeds between samples are interpolated linearly, as chassis-dynamometer drivers'
    aids do.
    """

    name: str
    time: np.ndarray
    speed: np.ndarray

    def __post_init__(self) -> None:
        _validate(self.name, self.time, self.speed)

    @classmethod
    def from_arrays(cls, name: str, time_s: np.ndarray, speed_kmh: np.ndarray) -> DriveCycle:
        """Cycle from times [s] and speeds in km/h (the file convention)."""
        t = np.asarray(time_s, dtype=float)
        v = np.asarray(speed_kmh, dtype=float) / 3.6
        return cls(name, t, v)

    @property
    def duration(self) -> float:
        """Length [s]."""
        return float(self.time[-1] - self.time[0])

    @property
    def speed_kmh(self) -> np.ndarray:
        return self.speed * 3.6

    @property
    def distance(self) -> float:
        """Distance [m] (trapezoidal)."""
        return float(np.trapezoid(self.speed, self.time))

    def speed_at(self, t: float | np.ndarray) -> np.ndarray | float:
        """Reference speed [m/s] at ``t`` (held at the ends)."""
        return np.interp(t, self.time, self.speed)

    def acceleration_at(self, t: float | np.ndarray, window: float = 1.0) -> np.ndarray | float:
        """Reference acceleration [m/s²] as the central difference over ``window`` [s]."""
        return (
            self.speed_at(np.asarray(t) + window / 2) - self.speed_at(np.asarray(t) - window / 2)
        ) / window

    def segment(self, start: float, duration: float) -> DriveCycle:
        """The part from ``start`` [s] for ``duration`` [s], re-timed to start at 0."""
        if duration <= 0 or start < self.time[0] or start >= self.time[-1]:
            raise CycleError(
                f"cycle '{self.name}': segment start {start} s / duration {duration} s outside "
                f"0–{self.duration:g} s"
            )
        end = min(start + duration, float(self.time[-1]))
        inner = self.time[(self.time > start) & (self.time < end)]
        t = np.concatenate([[start], inner, [end]])
        speed = np.asarray(self.speed_at(t))  # an array, since t is one
        return DriveCycle(f"{self.name}[{start:g}+{end - start:g}s]", t - start, speed)

    def to_dict(self) -> dict[str, object]:
        return {"name": self.name, "duration_s": self.duration, "distance_km": self.distance / 1e3}


def _validate(name: str, t: np.ndarray, v: np.ndarray) -> None:
    if t.ndim != 1 or t.shape != v.shape or len(t) < 2:
        raise CycleError(f"cycle '{name}': needs at least two (time, speed) rows of equal length")
    bad = np.where(~np.isfinite(t))[0]
    if bad.size:
        raise CycleError(f"cycle '{name}': time is not finite in row {bad[0] + 1}")
    bad = np.where(np.diff(t) <= 0)[0]
    if bad.size:
        i = bad[0]
        raise CycleError(
            f"cycle '{name}': time must increase; sample {i + 2} has {t[i + 1]:g} s "
            f"after {t[i]:g} s"
        )
    bad = np.where(~np.isfinite(v))[0]
    if bad.size:
        raise CycleError(f"cycle '{name}': speed is not finite at t = {t[bad[0]]:g} s")
    bad = np.where(v < 0)[0]
    if bad.size:
        raise CycleError(f"cycle '{name}': negative speed at t = {t[bad[0]]:g} s")


def load_cycle(name_or_path: str | Path) -> DriveCycle:
    """A standard cycle by name (``udds``, ``hwfet``, ``wltc``, ``nedc``) or a CSV file.

    CSV files have the header ``time_s,speed_kmh`` (or ``time_s,speed_mps``).

    Raises
    ------
    CycleError
        Unknown name, unreadable file, missing columns, or invalid data (with the row).
    """
    key = str(name_or_path).lower()
    if key in STANDARD_CYCLES:
        text = resources.files("ptctrl.data.cycles").joinpath(STANDARD_CYCLES[key]).read_text()
        return _parse(key, text)
    path = Path(name_or_path)
    if not path.is_file():
        known = ", ".join(STANDARD_CYCLES)
        raise CycleError(f"'{name_or_path}' is neither a standard cycle ({known}) nor a file")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise CycleError(f"{path}: cannot read: {exc}") from None
    return _parse(path.stem, text, str(path))


def _parse(name: str, text: str, where: str | None = None) -> DriveCycle:
    where = where or name
    rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    if not rows:
        raise CycleError(f"{where}: empty file")
    header = [h.strip() for h in rows[0]]
    if "time_s" not in header or not ({"speed_kmh", "speed_mps"} & set(header)):
        raise CycleError(
            f"{where}: header must be 'time_s,speed_kmh' (or speed_mps), got {','.join(header)}"
        )
    it = header.index("time_s")
    unit = "speed_kmh" if "speed_kmh" in header else "speed_mps"
    iv = header.index(unit)
    t, v = [], []
    for k, row in enumerate(rows[1:], start=2):
        try:
            t.append(float(row[it]))
            v.append(float(row[iv]))
        except (ValueError, IndexError):
            raise CycleError(f"{where}: row {k} is not two numbers: {','.join(row)}") from None
    factor = 1.0 if unit == "speed_kmh" else 3.6
    return DriveCycle.from_arrays(name, np.array(t), np.array(v) * factor)
