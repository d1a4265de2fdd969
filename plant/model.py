"""The nonlinear model of the electro-hydraulic actuator, eqs (1)-(6) of the paper.

State y = (x, v, p_i, p_o, x_sp):
    x    piston position [m]           v    piston velocity [m/s]
    p_i  inlet chamber pressure [Pa]   p_o  outlet chamber pressure [Pa]
    x_sp spool displacement [m]
Input: the valve command u [1], held constant over each call of `HydraulicActuator.advance`.
"""
import math

from .integrator import DormandPrince, System
from .parameters import PlantParameters

DESCRIPTION = "Electro-hydraulic actuator (valve, two chambers, piston, spring load), eqs (1)-(6) and Table 1"
# The outputs of HydraulicActuator.values, in order: name, unit, description (the FMUs declare them from here).
OUTPUTS = (("F", "N", "net hydraulic force on the piston, A_i p_i - A_o p_o"),
           ("x", "m", "piston position"),
           ("v", "m/s", "piston velocity"),
           ("p_i", "Pa", "inlet chamber pressure"),
           ("p_o", "Pa", "outlet chamber pressure"),
           ("x_sp", "m", "servo valve spool displacement"))
NAMES = tuple(name for name, _, _ in OUTPUTS)   # the keys of HydraulicActuator.outputs
DEFAULT_TOLERANCE = 1e-6  # integrator rtol: 2.4e-5 of each output's range at 3 ms measured, tests hold < 1e-3


def kernel() -> str:
    """Which build of this module runs: "compiled" (the C extension module `hydraulic-vsc build` puts in the
    plant FMU, see hydraulic_vsc/compiled.py) or "Python" (this file)."""
    return "Python" if __file__.endswith(".py") else "compiled"


def signed_root(dp: float, dp_lam: float) -> float:
    """sign(dp) sqrt(|dp|), regularised below dp_lam [Pa] to a linear law.

    The turbulent orifice law has infinite slope at dp = 0, which makes the pressure equations
    infinitely stiff when a chamber pressure reaches p_s or p_e. dp / (dp^2 + dp_lam^2)^(1/4)
    (Modelica's regRoot) is smooth, odd, and within (dp_lam/dp)^2 / 4 of sqrt(|dp|) above dp_lam.
    """
    return dp / math.sqrt(math.sqrt(dp * dp + dp_lam * dp_lam))


def _orifices(g, x_sp, p_i, p_o, p_s, p_e, dp_lam):
    if x_sp >= 0.0:  # extension: supply -> inlet chamber, outlet chamber -> return
        return g * x_sp * signed_root(p_s - p_i, dp_lam), g * x_sp * signed_root(p_o - p_e, dp_lam)
    return g * x_sp * signed_root(p_i - p_e, dp_lam), g * x_sp * signed_root(p_s - p_o, dp_lam)  # retraction


def flows(p: PlantParameters, x_sp: float, p_i: float, p_o: float):
    """Orifice flows (q_i, q_o) [m3/s] of eqs (2)-(3): q_i into the inlet chamber, q_o out of the outlet one."""
    return _orifices(p.C_d * p.w * math.sqrt(2.0 / p.rho), x_sp, p_i, p_o, p.p_s, p.p_e, p.dp_lam)


def spool_target(p: PlantParameters, u: float) -> float:
    """The spool position the command u asks for, k_sp u, within the travel limit +-x_sp_max [m] (of p, or of
    a RightHandSide, which binds the two)."""
    return min(max(p.k_sp * u, -p.x_sp_max), p.x_sp_max)


class RightHandSide(System):
    """dy/dt as a function of the state alone, for the command u held: eqs (1), (4), (5), (6).

    The parameters are bound once, as attributes, because the integrator calls `derivatives` about fifteen
    times per 3 ms exchange step. A chamber at the cavitation pressure p_cav does not fall further: its
    pressure derivative is cut to zero (the vapour volume that would form is not modelled). The spool
    heads for spool_target(p, u) with time constant tau; with valve_dynamics False it is there at once
    (the caller sets x_sp) and its derivative is zero, as it is for a stuck spool, which stays where it is.
    """

    def __init__(self, p: PlantParameters, u: float, valve_dynamics: bool = True, stuck: bool = False):
        self.g = p.C_d * p.w * math.sqrt(2.0 / p.rho)
        self.A_i, self.A_o, self.d, self.k_e, self.x_e, self.m_a = p.A_i, p.A_o, p.d, p.k_e, p.x_e, p.m_a
        self.p_s, self.p_e, self.dp_lam, self.p_cav = p.p_s, p.p_e, p.dp_lam, p.p_cav
        self.c_i, self.c_o, self.tau = p.beta / p.V_i, p.beta / p.V_o, p.tau
        self.k_sp, self.x_sp_max = p.k_sp, p.x_sp_max
        self.moving = valve_dynamics and not stuck
        self.hold(u)

    def hold(self, u: float) -> None:
        """Hold the command u [1]: the spool heads for spool_target (the spool's gain and travel limit are
        bound here with the other parameters)."""
        self.spool = spool_target(self, u)

    def derivatives(self, x, v, p_i, p_o, x_sp):
        """(dx/dt, dv/dt, dp_i/dt, dp_o/dt, dx_sp/dt) at the state (x, v, p_i, p_o, x_sp)."""
        q_i, q_o = _orifices(self.g, x_sp, p_i, p_o, self.p_s, self.p_e, self.dp_lam)
        dp_i, dp_o = self.c_i * (q_i - self.A_i * v), self.c_o * (-q_o + self.A_o * v)
        if p_i <= self.p_cav and dp_i < 0.0:   # cavitation: a chamber stretched at p_cav holds its pressure
            dp_i = 0.0
        if p_o <= self.p_cav and dp_o < 0.0:
            dp_o = 0.0
        return (v,
                ((self.A_i * p_i - self.A_o * p_o) - self.d * v - self.k_e * (x - self.x_e)) / self.m_a,
                dp_i,
                dp_o,
                (self.spool - x_sp) / self.tau if self.moving else 0.0)

    def __call__(self, y):
        """dy/dt at the state y, a sequence (x, v, p_i, p_o, x_sp), for solvers that hold it as one."""
        return self.derivatives(y[0], y[1], y[2], y[3], y[4])


def rhs_of(p: PlantParameters, u: float, valve_dynamics: bool = True, stuck: bool = False) -> RightHandSide:
    """dy/dt for the command u held, a function of the state y alone (see RightHandSide)."""
    return RightHandSide(p, u, valve_dynamics, stuck)


def derivatives(p: PlantParameters, y, u: float, valve_dynamics: bool = True, stuck: bool = False):
    """dy/dt for state y under command u (see RightHandSide)."""
    return rhs_of(p, u, valve_dynamics, stuck)(y)


def force(p: PlantParameters, p_i: float, p_o: float) -> float:
    """Net hydraulic force on the piston F = A_i p_i - A_o p_o [N]."""
    return p.A_i * p_i - p.A_o * p_o


class HydraulicActuator:
    """The actuator as a sampled system: hold u, advance the state by h.

    The integrator is adaptive (Dormand-Prince 5(4)) because the hydraulic mode of Table 1,
    sqrt(beta (A_i^2/V_i + A_o^2/V_o) / m_a) / 2 pi ~ 188 Hz with ~3.5 % damping, is faster than a
    3 ms exchange step; its step size is kept from one exchange step to the next.
    """

    def __init__(self, params: PlantParameters, x0=0.0, v0=0.0, p_i0=None, p_o0=None,
                 valve_dynamics=True, tolerance=DEFAULT_TOLERANCE, stuck=False):
        params.validate()
        self.params = params
        self.valve_dynamics = bool(valve_dynamics)
        self._stuck = bool(stuck)   # a sticking valve: the spool stays where it is, whatever the command
        half = 0.5 * (params.p_s + params.p_e)
        self.y = (float(x0), float(v0), half if p_i0 is None else float(p_i0),
                  half if p_o0 is None else float(p_o0), 0.0)
        # Error scales: a typical magnitude of each state, so that one tolerance serves all units.
        scale = (1e-2, 1e-1, params.p_s, params.p_s, params.k_sp)
        self._solver = DormandPrince(tolerance, [tolerance * s for s in scale])
        self.u = 0.0
        self.retune()

    @property
    def stuck(self) -> bool:
        """A sticking valve: the spool stays where it is, whatever the command; a change takes effect at once."""
        return self._stuck

    @stuck.setter
    def stuck(self, stuck: bool) -> None:
        self._stuck = bool(stuck)
        self.retune()

    def retune(self) -> None:
        """Take in the current parameters and `stuck`, for the command held: the right-hand side is built anew
        (call it after a change of `params`; set_command alone keeps the values last taken in)."""
        self._rhs = rhs_of(self.params, self.u, self.valve_dynamics, self._stuck)
        self.set_command(self.u)
        self._update_outputs()   # F's areas are parameters too

    def set_command(self, u: float) -> None:
        """Apply the command u [1], with the parameters as last taken in (retune); a static valve's spool jumps
        to spool_target at once, unless it is stuck."""
        self.u = float(u)
        self._rhs.hold(self.u)
        if not (self.valve_dynamics or self._stuck):
            self.y = self.y[:4] + (self._rhs.spool,)
            self._update_outputs()   # else the state, and the outputs with it, are as they were

    def advance(self, h: float) -> None:
        """Integrate over h [s] with the command held. Raises ArithmeticError if the state blows up."""
        self.y = self._solver.integrate(self._rhs, self.y, h)
        self._update_outputs()

    @property
    def outputs(self) -> dict:
        """{name: value} of the outputs (OUTPUTS) of the current state."""
        return dict(zip(NAMES, self.values))

    def _update_outputs(self):
        # values: F [N], x [m], v [m/s], p_i [Pa], p_o [Pa], x_sp [m] (OUTPUTS' order) of the current state.
        # Made once per state change, because an FMU reads them several times an exchange step.
        self.values = (force(self.params, self.y[2], self.y[3]), *self.y)
