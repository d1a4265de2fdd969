"""Co-simulation wrapper of the rig's sensors (plant/sensor.py, FMI 2.0 and 3.0): maps FMI variables to the model.

The measurements are functions of the current inputs (direct feedthrough): placed between the plant and the
controller, the sample at t_k reaches the controller at t_k. All parameters but the seed are tunable, so a
scenario event can turn noise or quantisation on part-way through a run.
"""
from ..plant.sensor import DESCRIPTION, INPUTS, OUTPUTS, Sensor, SensorParameters
from .access import Entry, Slot
from .declared import C, Declared, DefaultExperiment


class RigSensor(Declared):
    description = DESCRIPTION
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.params = SensorParameters()
        self.inputs = [0.0, 0.0, 0.0]   # F, x, v: Sensor.measure's arguments
        self._sensor = self._sample = None
        for i, (name, unit, text) in enumerate(INPUTS):
            self.declare(name, float, C.input, text, unit=unit, start=0.0,
                         setter=Slot(self.inputs, i, self, "_sample"))
        sample = self.sample   # one object: the outputs read in one call are read with one measurement
        for i, (name, unit, text) in enumerate(OUTPUTS):
            self.declare(name, float, C.output, text, unit=unit, depends=[n for n, _, _ in INPUTS],
                         getter=Entry(sample, i))
        self.declare_parameters(self.params, self._invalidate, tunable=("noise_F", "q_F", "noise_v", "q_x", "v_from_x"))

    def _invalidate(self, name=None):
        self._sample = None
        if self._sensor is not None:
            try:
                self.params.validate()
            except ValueError as e:
                self.fail(f"invalid parameter: {e}")

    @property
    def sensor(self):
        if self._sensor is None:
            try:
                self._sensor = Sensor(self.params)
            except ValueError as e:
                self.fail(f"invalid parameter: {e}")
        return self._sensor

    def sample(self):
        """(F_m, x_m, v_m) of the current inputs, measured once until an input or a parameter changes."""
        if self._sample is None:
            self._sample = self.sensor.measure(*self.inputs)
        return self._sample

    def exit_initialization_mode(self):
        self._sensor = self._sample = None   # parameters set in initialization mode, the seed among them

    def do_step(self, current_time, step_size):
        _, x, _ = self.inputs   # F, x, v
        self.sensor.advance(x, step_size)
        self._sample = None
        return True
