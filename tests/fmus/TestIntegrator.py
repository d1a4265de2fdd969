"""dy/dt = u integrated exactly over a step (u held): no direct feedthrough."""
from pythonfmu import Fmi2Causality as C

from hvsc_tests.fmu_src.fmi2 import DescribedSlave


class TestIntegrator(DescribedSlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u, self.y, self.y0 = 0.0, 1.0, 1.0
        self.declare("u", float, C.input, "rate", start=0.0)
        self.declare("y", float, C.output, "integral", depends=())
        self.declare("y0", float, C.parameter, "initial value")

    def exit_initialization_mode(self):
        self.y = self.y0

    def do_step(self, t, h):
        self.y += self.u * h
        return True
