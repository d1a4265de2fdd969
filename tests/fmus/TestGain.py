"""y = k x at once: direct feedthrough."""
from pythonfmu import Fmi2Causality as C

from hvsc_tests.fmu_src.fmi2 import DescribedSlave


class TestGain(DescribedSlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x, self.k = 0.0, -1.0
        self.declare("x", float, C.input, "input", start=0.0)
        self.declare("y", float, C.output, "k x", depends=("x",), getter=lambda: self.k * self.x)
        self.declare("k", float, C.parameter, "gain")

    def do_step(self, t, h):
        return True
