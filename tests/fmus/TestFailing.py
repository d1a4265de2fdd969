"""Outputs its time; from fail_at on, a step fails: mode 1 returns Discard, mode 2 raises (Fatal)."""
from pythonfmu import Fmi2Causality as C
from pythonfmu.enums import Fmi2Status

from hvsc_tests.fmu_src.fmi2 import DescribedSlave


class TestFailing(DescribedSlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t, self.fail_at, self.mode = 0.0, 0.05, 1
        self.declare("t", float, C.output, "time", depends=())
        self.declare("fail_at", float, C.parameter, "time of the failure")
        self.declare("mode", int, C.parameter, "1 discard, 2 fatal")

    def do_step(self, t, h):
        if t + h > self.fail_at + 1e-12:
            if self.mode == 2:
                self.fail(f"boom at {t + h:g}")
            self.log(f"cannot step to {t + h:g}", Fmi2Status.error)
            return False
        self.t = t + h
        return True
