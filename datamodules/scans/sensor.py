"""Spinning LiDAR sensor models (`conf/sensor/*.yaml`): beam geometry and the measurement model."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from omegaconf import OmegaConf

from datamodules.configs import CONFIG_DIR
from datamodules.errors import DataError

SENSOR_CONFIGS = CONFIG_DIR / "sensor"


@dataclass(frozen=True)
class Sensor:
    """A rotating multi-beam LiDAR.

    elevations_deg: one elevation angle per laser, top to bottom. azimuth_step_deg: horizontal angle
    between firings. Measurement model: Gaussian range noise (`range_noise`, m); returns dropped with a
    base probability, more on dark (reflectivity below `dark_reflectivity`) and grazing surfaces;
    intensity = gain · reflectivity · (a + (1-a)·cos incidence) · exp(-range/attenuation) + noise,
    clipped to [0, 1] and quantised to `intensity_step`.
    """

    name: str
    elevations_deg: list[float]
    azimuth_step_deg: float
    max_range: float
    min_range: float = 0.9
    mount_height: float = 1.73
    range_noise: float = 0.02
    dropout: float = 0.02
    dark_reflectivity: float = 0.08
    dark_dropout: float = 0.6
    grazing_cos: float = 0.15
    grazing_dropout: float = 0.7
    ambient: float = 0.3
    attenuation: float = 150.0
    intensity_noise: float = 0.03
    intensity_step: float = 0.01
    gain_spread: float = 0.1

    def __post_init__(self) -> None:
        if len(self.elevations_deg) == 0 or self.azimuth_step_deg <= 0 or self.max_range <= self.min_range:
            raise DataError(f"sensor {self.name!r}: needs elevation angles, a positive azimuth step and "
                            "max_range > min_range")

    @property
    def lasers(self) -> int:
        return len(self.elevations_deg)

    @property
    def columns(self) -> int:
        return int(round(360.0 / self.azimuth_step_deg))

    def laser_gains(self) -> np.ndarray:
        """Fixed per-laser intensity calibration gains (seeded by the sensor name, like a real unit)."""
        rng = np.random.default_rng(sum(map(ord, self.name)))
        return 1.0 + self.gain_spread * rng.uniform(-1, 1, self.lasers)

    def directions(self, azimuth_offset_deg: float = 0.0) -> np.ndarray:
        """(lasers, columns, 3) unit beam directions in the sensor frame."""
        elev = np.deg2rad(np.asarray(self.elevations_deg, np.float64))[:, None]
        azim = np.deg2rad(azimuth_offset_deg + self.azimuth_step_deg * np.arange(self.columns))[None, :]
        return np.stack(np.broadcast_arrays(np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim),
                                            np.sin(elev)), axis=-1)


def available_sensors() -> list[str]:
    return sorted(p.stem for p in SENSOR_CONFIGS.glob("*.yaml"))


def load_sensor(name: str) -> Sensor:
    """The sensor model `conf/sensor/<name>.yaml`."""
    path = SENSOR_CONFIGS / f"{name}.yaml"
    if not path.is_file():
        raise DataError(f"unknown sensor {name!r} (key sensor): choose one of {', '.join(available_sensors())}")
    cfg = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    cfg.pop("_target_", None)
    return Sensor(**cfg)
