"""The rig's measurement chain: the force and velocity the controller gets, with a sensor's noise and
resolution, and optionally a velocity differentiated from a position encoder. Samples are taken at the
exchange times t_k; each sample has its own noise draw, from a seeded generator, so runs repeat exactly."""
import math
import random
from dataclasses import dataclass

from ..hvsc_spec import check_fields, param as _p

DESCRIPTION = ("Force and velocity sensors of the rig: white noise, quantisation, and a velocity from a "
               "differentiated position encoder")
INPUTS = (("F", "N", "true hydraulic force"), ("x", "m", "true piston position"), ("v", "m/s", "true piston velocity"))
OUTPUTS = (("F_m", "N", "measured force: quantise(F + noise_F n, q_F)"),
           ("x_m", "m", "encoder position: quantise(x, q_x)"),
           ("v_m", "m/s", "measured velocity: v + noise_v n, or (x_m(t_k) - x_m(t_(k-1))) / h with v_from_x"))


@dataclass
class SensorParameters:
    noise_F: float = _p(0.0, "N", "standard deviation of the white noise on the force (0: none)", min=0.0)
    q_F: float = _p(0.0, "N", "resolution (quantisation step) of the force measurement (0: none)", min=0.0)
    noise_v: float = _p(0.0, "m/s", "standard deviation of the white noise on the velocity (0: none)", min=0.0)
    q_x: float = _p(0.0, "m", "resolution of the position encoder (0: none)", min=0.0)
    v_from_x: bool = _p(False, None, "true: the velocity is the encoder position differenced over the exchange "
                        "step (0 at the first sample); false: a velocity sensor with noise_v")
    seed: int = _p(0, None, "seed of the noise generator", min=0)

    def validate(self) -> None:
        check_fields(self)


def quantise(value: float, q: float) -> float:
    """value rounded to the nearest multiple of q (halves away from zero); value itself for q = 0."""
    if q <= 0.0:
        return value
    return q * math.copysign(math.floor(abs(value) / q + 0.5), value)


class Sensor:
    """measure(F, x, v) gives the sample at the current exchange; advance(x, h) closes it, before the step."""

    def __init__(self, params: SensorParameters):
        params.validate()
        self.params = params
        self._random = random.Random(params.seed)
        self._x_before, self._h = None, None   # the encoder position at t_(k-1), and t_k - t_(k-1) [m, s]
        self._draw()

    def _draw(self):
        # both draws at every sample, so that turning one noise on does not change the other's sequence
        self._n_F, self._n_v = self._random.gauss(0.0, 1.0), self._random.gauss(0.0, 1.0)

    def measure(self, F: float, x: float, v: float):
        """(F_m [N], x_m [m], v_m [m/s]) of the true F, x, v at this sample, with the current parameters."""
        p = self.params
        x_m = quantise(x, p.q_x)
        if p.v_from_x:
            v_m = 0.0 if self._x_before is None else (x_m - self._x_before) / self._h
        else:
            v_m = v + p.noise_v * self._n_v
        return quantise(F + p.noise_F * self._n_F, p.q_F), x_m, v_m

    def advance(self, x: float, h: float) -> None:
        """End the sample with true position x; the next is h [s] later."""
        self._x_before, self._h = quantise(x, self.params.q_x), h
        self._draw()
