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
        n = len(y)
        t, k1 = 0.0, f(y)
        h = self.h if self.h is not None else span
        for _ in range(self.max_steps):
            last = h >= span - t
            if last:
                h = span - t
            ks = [k1]
            for i in range(1, 6):
                a = _A[i]
                ks.append(f(tuple(y[j] + h * sum(a[s] * ks[s][j] for s in range(i)) for j in range(n))))
            y_new = tuple(y[j] + h * sum(_B[s] * ks[s][j] for s in range(6)) for j in range(n))
            k7 = f(y_new)
            ks.append(k7)
            err = 0.0
            for j in range(n):
                e = h * sum(_E[s] * ks[s][j] for s in range(7))
                sc = self.atol[j] + self.rtol * max(abs(y[j]), abs(y_new[j]))
                err += (e / sc) ** 2
            err = math.sqrt(err / n)
            if not math.isfinite(err):
                raise ArithmeticError("the state is no longer finite")
            if err <= 1.0:
                t += h
                y, k1 = y_new, k7
                if not last:
                    self.h = h
            if err <= 1.0 and last:
                return y
            h *= 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        raise ArithmeticError(f"no convergence within {self.max_steps} steps")
