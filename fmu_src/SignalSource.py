"""Co-simulation signal source (FMI 2.0 and 3.0): y(t) of one of the master's signal types (hvsc_spec/signals.py).

SSP 1.0 systems have no signal sources, so an exported system carries each scenario signal as one of
these. y at a communication point is the signal's value there: after doStep(t, h), y = f(t + h).
"""
from ..hvsc_spec.signals import CODES, KEYS, make_signal
from .declared import C, Declared, DefaultExperiment

# the Real parameters: the keys of all kinds but table
REALS = (("value", "constant's value"), ("time", "step's time [s]"), ("initial", "step's or ramp's initial value"),
         ("final", "step's or ramp's final value"), ("start_time", "ramp's or sine's start time [s]"),
         ("duration", "ramp's duration [s]"), ("amplitude", "sine's amplitude"),
         ("frequency", "sine's frequency [Hz]"), ("offset", "sine's offset"), ("phase", "sine's phase [rad]"))


class SignalSource(Declared):
    description = "A signal source: constant, step, ramp or sine, as the hydraulic-vsc master's signals"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=0.003)
    independent = "t"   # `time` is the step's time, a parameter

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.type = 1
        self.declare("type", int, C.parameter, "1 constant, 2 step, 3 ramp, 4 sine", min=1, max=4)
        for name, text in REALS:
            setattr(self, name, 1.0 if name in ("duration", "frequency") else 0.0)
            self.declare(name, float, C.parameter, text)
        self.y = 0.0
        self.declare("y", float, C.output, "the signal's value at the communication point", depends=())
        self._f = None
        self._start = 0.0

    def setup_experiment(self, start_time, *rest):   # FMI 3.0 (pythonfmu3) never calls it: start 0
        self._start = start_time

    def exit_initialization_mode(self):
        kind = CODES.get(self.type)
        try:
            self._f = make_signal({"type": kind, **{k: getattr(self, k) for k in KEYS.get(kind, ())}},
                                  self.instance_name)
        except ValueError as e:
            self.fail(f"invalid parameter: {e}")
        self.y = self._f(self._start)

    def do_step(self, current_time, step_size):
        self.y = self._f(current_time + step_size)
        return True
