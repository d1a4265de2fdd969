"""Adaptive explicit Runge-Kutta integration with Dormand-Prince 5(4) coefficients, for a system of five states.

Written for a handful of states in plain Python floats: for five states, numpy's per-call overhead costs more
than the arithmetic. The five states are five scalars, not a sequence, and the stages are written out, so that
the compiled kernel (hydraulic_vsc/compiled.py, integrator.pxd) keeps them all in C doubles.
"""
import math

# Dormand & Prince (1980), the tableau of scipy's RK45 and MATLAB's ode45. The nodes c (0, 1/5, 3/10, 4/5, 8/9,
# 1) do not enter: the system is autonomous. b2 and e2 are 0.
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# Difference between the 5th-order solution and the embedded 4th-order one (7th stage is FSAL).
E1, E3, E4, E5, E6, E7 = 71 / 57600, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40


class System:
    """An autonomous system dy/dt = f(y) of five states y0 ... y4, as DormandPrince sees it."""

    def derivatives(self, y0, y1, y2, y3, y4):
        """(dy0/dt, ..., dy4/dt) at the state (y0, ..., y4)."""
        raise NotImplementedError


class DormandPrince:
    """Integrates a System over a given span with error control.

    rtol is relative, atol a sequence of absolute tolerances, one per state. The last accepted
    step size is remembered, so consecutive spans start at a step that is known to work.
    """

    def __init__(self, rtol, atol, max_steps=100_000):
        self.rtol = rtol
        self.atol = tuple(atol)
        self.max_steps = max_steps
        self.h = 0.0   # the last accepted step size [s], 0 before the first

    def integrate(self, f, y, span):
        """The state y (a tuple of five) advanced by `span` under the System f."""
        y0, y1, y2, y3, y4 = y
        k10, k11, k12, k13, k14 = f.derivatives(y0, y1, y2, y3, y4)
        t = 0.0
        h = self.h if self.h > 0.0 else span
        for _ in range(self.max_steps):
            last = h >= span - t
            if last:
                h = span - t
            z0, z1, z2, z3, z4, k70, k71, k72, k73, k74, err = self._trial(f, h, y0, y1, y2, y3, y4,
                                                                           k10, k11, k12, k13, k14)
            if not math.isfinite(err):
                raise ArithmeticError("the state is no longer finite")
            if err <= 1.0:
                t += h
                y0, y1, y2, y3, y4 = z0, z1, z2, z3, z4
                k10, k11, k12, k13, k14 = k70, k71, k72, k73, k74
                if not last:
                    self.h = h
            if err <= 1.0 and last:
                return (y0, y1, y2, y3, y4)
            h *= 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        raise ArithmeticError(f"no convergence within {self.max_steps} steps")

    def _trial(self, f, h, y0, y1, y2, y3, y4, k10, k11, k12, k13, k14):
        """One step of h from the state y, k1 its derivatives (kSI: stage S's derivative of state I): the state
        after it (z), the derivatives there (k7, the next step's k1) and the RMS of the states' errors scaled by
        their tolerances (w)."""
        k20, k21, k22, k23, k24 = f.derivatives(y0 + h * A21 * k10, y1 + h * A21 * k11, y2 + h * A21 * k12,
                                                y3 + h * A21 * k13, y4 + h * A21 * k14)
        k30, k31, k32, k33, k34 = f.derivatives(y0 + h * (A31 * k10 + A32 * k20), y1 + h * (A31 * k11 + A32 * k21),
                                                y2 + h * (A31 * k12 + A32 * k22), y3 + h * (A31 * k13 + A32 * k23),
                                                y4 + h * (A31 * k14 + A32 * k24))
        k40, k41, k42, k43, k44 = f.derivatives(y0 + h * (A41 * k10 + A42 * k20 + A43 * k30),
                                                y1 + h * (A41 * k11 + A42 * k21 + A43 * k31),
                                                y2 + h * (A41 * k12 + A42 * k22 + A43 * k32),
                                                y3 + h * (A41 * k13 + A42 * k23 + A43 * k33),
                                                y4 + h * (A41 * k14 + A42 * k24 + A43 * k34))
        k50, k51, k52, k53, k54 = f.derivatives(y0 + h * (A51 * k10 + A52 * k20 + A53 * k30 + A54 * k40),
                                                y1 + h * (A51 * k11 + A52 * k21 + A53 * k31 + A54 * k41),
                                                y2 + h * (A51 * k12 + A52 * k22 + A53 * k32 + A54 * k42),
                                                y3 + h * (A51 * k13 + A52 * k23 + A53 * k33 + A54 * k43),
                                                y4 + h * (A51 * k14 + A52 * k24 + A53 * k34 + A54 * k44))
        k60, k61, k62, k63, k64 = f.derivatives(y0 + h * (A61 * k10 + A62 * k20 + A63 * k30 + A64 * k40 + A65 * k50),
                                                y1 + h * (A61 * k11 + A62 * k21 + A63 * k31 + A64 * k41 + A65 * k51),
                                                y2 + h * (A61 * k12 + A62 * k22 + A63 * k32 + A64 * k42 + A65 * k52),
                                                y3 + h * (A61 * k13 + A62 * k23 + A63 * k33 + A64 * k43 + A65 * k53),
                                                y4 + h * (A61 * k14 + A62 * k24 + A63 * k34 + A64 * k44 + A65 * k54))
        z0 = y0 + h * (B1 * k10 + B3 * k30 + B4 * k40 + B5 * k50 + B6 * k60)
        z1 = y1 + h * (B1 * k11 + B3 * k31 + B4 * k41 + B5 * k51 + B6 * k61)
        z2 = y2 + h * (B1 * k12 + B3 * k32 + B4 * k42 + B5 * k52 + B6 * k62)
        z3 = y3 + h * (B1 * k13 + B3 * k33 + B4 * k43 + B5 * k53 + B6 * k63)
        z4 = y4 + h * (B1 * k14 + B3 * k34 + B4 * k44 + B5 * k54 + B6 * k64)
        k70, k71, k72, k73, k74 = f.derivatives(z0, z1, z2, z3, z4)
        a0, a1, a2, a3, a4 = self.atol
        r = self.rtol
        w0 = h * (E1 * k10 + E3 * k30 + E4 * k40 + E5 * k50 + E6 * k60 + E7 * k70) / (a0 + r * max(abs(y0), abs(z0)))
        w1 = h * (E1 * k11 + E3 * k31 + E4 * k41 + E5 * k51 + E6 * k61 + E7 * k71) / (a1 + r * max(abs(y1), abs(z1)))
        w2 = h * (E1 * k12 + E3 * k32 + E4 * k42 + E5 * k52 + E6 * k62 + E7 * k72) / (a2 + r * max(abs(y2), abs(z2)))
        w3 = h * (E1 * k13 + E3 * k33 + E4 * k43 + E5 * k53 + E6 * k63 + E7 * k73) / (a3 + r * max(abs(y3), abs(z3)))
        w4 = h * (E1 * k14 + E3 * k34 + E4 * k44 + E5 * k54 + E6 * k64 + E7 * k74) / (a4 + r * max(abs(y4), abs(z4)))
        err = w0 ** 2 + w1 ** 2 + w2 ** 2 + w3 ** 2 + w4 ** 2   # in the states' order: the last bits depend on it
        return z0, z1, z2, z3, z4, k70, k71, k72, k73, k74, math.sqrt(err / 5)
