"""FMI 3.0 (pythonfmu3): Int32, Int64, UInt64, Boolean and Float64 in and out, a String parameter, an array
output; no direct feedthrough (each output is set in do_step from the inputs held over the step)."""
import numpy as np
from pythonfmu3 import (Boolean, Dimension, Fmi3Causality as C, Fmi3Slave, Fmi3Variability as V, Float64, Int32,
                        Int64, String, UInt64)


class Typed3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time, self.r, self.r_sum, self.n, self.count, self.inc = 0.0, 0.0, 0.0, 0, 0, 1
        self.flag, self.on, self.label = False, False, "typed"
        self.pair = np.zeros(2)
        self.register_variable(Float64("time", causality=C.independent, variability=V.continuous))
        self.register_variable(Float64("r", causality=C.input, variability=V.continuous, start=0.0))
        self.register_variable(Int32("n", causality=C.input, variability=V.discrete, start=0))
        self.register_variable(Boolean("flag", causality=C.input, variability=V.discrete, start=False))
        self.register_variable(Float64("r_sum", causality=C.output, variability=V.continuous))
        self.register_variable(Int64("count", causality=C.output, variability=V.discrete))
        self.register_variable(Boolean("on", causality=C.output, variability=V.discrete))
        self.register_variable(Float64("pair", causality=C.output, variability=V.continuous,
                                       dimensions=[Dimension(start="2")]))
        self.register_variable(UInt64("inc", causality=C.parameter, variability=V.tunable, start=1))
        self.register_variable(String("label", causality=C.parameter, variability=V.fixed, start="typed"))

    def to_xml(self, model_options=dict()):   # no output depends directly on an input
        root = super().to_xml(model_options)
        for output in root.find("ModelStructure").findall("Output"):
            output.set("dependencies", "")
        return root

    def do_step(self, current_time, step_size):
        self.r_sum += self.r * step_size
        self.pair = np.array([self.r_sum, 2.0 * self.r_sum])
        self.count += self.inc * self.n
        self.on = self.flag
        return True
