"""FMI 3.0 (pythonfmu3): 64-bit whole numbers and arrays in and out. i (Int64) and n (UInt64) come out as
i_out and n_out, held over the step (no feedthrough); u is a Float64[2] input, gain a tunable Float64[2]
parameter; y = [gain[1] u[1], gain[2] u[2], u[1] + u[2]] depends directly on u (feedthrough), z integrates
u over each step (no feedthrough)."""
import numpy as np
from pythonfmu3 import (Dimension, Fmi3Causality as C, Fmi3Slave, Fmi3Variability as V, Float64, Int64, UInt64)


class Wide3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.i, self.n, self.i_out, self.n_out = 0.0, 0, 0, 0, 0
        self.u, self.gain, self.z = np.zeros(2), np.ones(2), np.zeros(2)
        two, three = [Dimension(start="2")], [Dimension(start="3")]
        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous))
        self.register_variable(Int64("i", causality=C.input, variability=V.discrete, start=0))
        self.register_variable(UInt64("n", causality=C.input, variability=V.discrete, start=0))
        self.register_variable(Float64("u", causality=C.input, variability=V.continuous, start=[0.0, 0.0],
                                       dimensions=two, setter=self._set_u))
        self.register_variable(Float64("gain", causality=C.parameter, variability=V.tunable, start=[1.0, 1.0],
                                       dimensions=two, setter=self._set_gain))
        self.register_variable(Int64("i_out", causality=C.output, variability=V.discrete))
        self.register_variable(UInt64("n_out", causality=C.output, variability=V.discrete))
        self.register_variable(Float64("y", causality=C.output, variability=V.continuous, dimensions=three,
                                       getter=lambda: [self.gain[0] * self.u[0], self.gain[1] * self.u[1],
                                                       self.u[0] + self.u[1]]))
        self.register_variable(Float64("z", causality=C.output, variability=V.continuous, dimensions=two))

    def _set_u(self, values):
        self.u = np.array(values, dtype=float)

    def _set_gain(self, values):
        self.gain = np.array(values, dtype=float)

    def to_xml(self, model_options=dict()):   # y (value reference 7) on u (3); nothing else on an input
        root = super().to_xml(model_options)
        for output in root.find("ModelStructure").findall("Output"):
            output.set("dependencies", "3" if output.get("valueReference") == "7" else "")
        return root

    def do_step(self, current_time, step_size):
        self.z = self.z + self.u * step_size
        self.i_out, self.n_out = self.i, self.n
        return True
