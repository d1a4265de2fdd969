"""Adaptive explicit Runge-Kutta integration with Dormand-Prince 5(4) coefficients.

Written for a handful of states in plain Python floats: for five states, numpy's per-call
overhead costs more than the arithmetic.
"""
import math

# Dormand & Prince (1980), the tableau of scipy's RK45 and MATLAB's ode45.
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
)
_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
# Difference between the 5th-order solution and the embedded 4th-order one (7th stage is FSAL).
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)


class DormandPrince:
    """Integrates an autonomous system dy/dt = f(y) over a given span with error control.

    rtol is relative, atol a sequence of absolute tolerances, one per state. The last accepted
    step size is remembered, so consecutive spans start at a step that is known to work.
    """

    def __init__(self, rtol, atol, max_steps=100_000):
        self.rtol = rtol
        self.atol = tuple(atol)
        self.max_steps = max_steps
        self.h = None

    def integrate(self, f, y, span):
        """y advanced by `span` under dy/dt = f(y). The stages are written out, not looped over: the
        generic double loop cost three times the arithmetic for five states."""
        (a21,), (a31, a32), (a41, a42, a43), (a51, a52, a53, a54), (a61, a62, a63, a64, a65) = _A[1:]
        b1, _, b3, b4, b5, b6 = _B
        e1, _, e3, e4, e5, e6, e7 = _E
        rtol, atol, n = self.rtol, self.atol, len(y)
        t, k1 = 0.0, f(y)
        h = self.h if self.h is not None else span
        for _ in range(self.max_steps):
            last = h >= span - t
            if last:
                h = span - t
            k2 = f([y_ + h * a21 * q1 for y_, q1 in zip(y, k1)])
            k3 = f([y_ + h * (a31 * q1 + a32 * q2) for y_, q1, q2 in zip(y, k1, k2)])
            k4 = f([y_ + h * (a41 * q1 + a42 * q2 + a43 * q3) for y_, q1, q2, q3 in zip(y, k1, k2, k3)])
            k5 = f([y_ + h * (a51 * q1 + a52 * q2 + a53 * q3 + a54 * q4)
                    for y_, q1, q2, q3, q4 in zip(y, k1, k2, k3, k4)])
            k6 = f([y_ + h * (a61 * q1 + a62 * q2 + a63 * q3 + a64 * q4 + a65 * q5)
                    for y_, q1, q2, q3, q4, q5 in zip(y, k1, k2, k3, k4, k5)])
            y_new = [y_ + h * (b1 * q1 + b3 * q3 + b4 * q4 + b5 * q5 + b6 * q6)
                     for y_, q1, q3, q4, q5, q6 in zip(y, k1, k3, k4, k5, k6)]
            k7 = f(y_new)
            err = 0.0
            for y_, z, q1, q3, q4, q5, q6, q7, tol in zip(y, y_new, k1, k3, k4, k5, k6, k7, atol):
                e = h * (e1 * q1 + e3 * q3 + e4 * q4 + e5 * q5 + e6 * q6 + e7 * q7)
                err += (e / (tol + rtol * max(abs(y_), abs(z)))) ** 2
            err = math.sqrt(err / n)
            if not math.isfinite(err):
                raise ArithmeticError("the state is no longer finite")
            if err <= 1.0:
                t += h
                y, k1 = y_new, k7
                if not last:
                    self.h = h
            if err <= 1.0 and last:
                return tuple(y)
            h *= 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        raise ArithmeticError(f"no convergence within {self.max_steps} steps")
