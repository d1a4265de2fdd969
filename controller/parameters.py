"""Parameters of the VSC force controller: the reaching law's gains and the model constants of eq (22).

The model constants are the controller's own nominal values (Table 1 by default): they may differ from
the plant's, which is how a robustness study mistunes the controller.
"""
from dataclasses import dataclass

from ..hvsc_spec import PSI, check_fields, param as _p

CONSTANT, CONSTANT_PLUS_PROPORTIONAL, POWER = 1, 2, 3
RATE_FORM, PRINTED_FORM = 1, 2
EQ22, INTEGRAL, ADAPTIVE = 1, 2, 3   # control structures: the paper's eq (22); the integral sliding mode
# (controller.integral); the same around a reference model with an estimate of k_e (controller.adaptive)


@dataclass(slots=True)
class ControllerParameters:
    reaching_law: int = _p(CONSTANT, "1", "reaching law: 1 constant (eq 15), 2 constant plus proportional (eq 17), "
                           "3 power (eq 19)", min=1, max=3)
    gain_form: int = _p(RATE_FORM, "1", "1: rate form, R = -(V_i/beta) gamma(sigma), so d(sigma)/dt = -gamma "
                        "in N/s; 2: the paper's printed form, R = -gamma(sigma) entered in eq (22) as is "
                        "(gains in m5/s)", min=1, max=2)
    K_sigma: float = _p(2000.0, "1", "reaching gain K_sigma: N/s for laws 1 and 2 and N^(1-alpha)/s for law 3 in "
                        "rate form (2000 N/s reaches a 1000 N step in 0.5 s); m5/s in printed form "
                        "(the paper's 5e-8)", min=0.0, positive=True)
    K_p: float = _p(2.0, "1", "proportional gain of law 2: 1/s in rate form, m5/(s.N) in printed form "
                    "(0: law 2 is the constant law)", min=0.0)
    alpha: float = _p(0.5, "1", "exponent of the power law 3, 0 <= alpha <= 1 (0: the constant law; 1: the "
                      "proportional approach sigma' = -K_sigma sigma, which never reaches the surface: eq (20) "
                      "gives an infinite T_r)", min=0.0, max=1.0)
    u_max: float = _p(10.0, "1", "saturation of the valve command |u| <= u_max (10: 1.2 mm of spool travel "
                      "with Table 1's k_sp)", min=0.0, positive=True)
    xi_floor: float = _p(0.05, "1", "guard of eq (22): xi is kept >= xi_floor times its value at "
                         "p_i = p_o = (p_s + p_e)/2, so u stays finite when a chamber reaches p_s or p_e",
                         min=0.0, max=1.0, positive=True)
    phi: float = _p(0.0, "N", "beyond the paper, off at 0: a boundary layer, sgn(sigma) replaced by "
                    "sat(sigma/phi) in the reaching laws, so the command is continuous within |sigma| < phi",
                    min=0.0)
    T_lead: float = _p(0.0, "s", "beyond the paper, off at 0: the velocity term of eq (22) uses the velocity "
                       "predicted T_lead ahead, v + T_lead dv/dt (dv/dt from the last two samples), to make up "
                       "for the lateness of the valve's response (h/2 of the held command, + tau of a valve lag, "
                       "+ h of jacobi coupling)", min=0.0)
    k_sp: float = _p(12e-5, "m", "servo valve spool position gain (Table 1)", min=0.0, positive=True)
    C_d: float = _p(0.61, "1", "servo valve coefficient of discharge (Table 1)", min=0.0, max=1.0, positive=True)
    w: float = _p(2.75e-2, "m", "servo valve orifice area gradient (Table 1)", min=0.0, positive=True)
    rho: float = _p(847.0, "kg/m3", "hydraulic fluid density (Table 1)", min=0.0, positive=True)
    A_i: float = _p(6.33e-4, "m2", "piston area, inlet chamber (Table 1)", min=0.0, positive=True)
    A_o: float = _p(6.33e-4, "m2", "piston area, outlet chamber (Table 1)", min=0.0, positive=True)
    V_i: float = _p(0.33e-4, "m3", "chamber volume, C = V_i/beta of eq (11) (Table 1)", min=0.0, positive=True)
    beta: float = _p(689e6, "Pa", "effective bulk modulus (Table 1)", min=0.0, positive=True)
    p_s: float = _p(2650 * PSI, "Pa", "supply pressure (2650 psi)", min=0.0, positive=True)
    p_e: float = _p(0.0, "Pa", "return pressure", min=0.0)
    # --- the second control structure, beyond the paper (controller/integral.py); eq (22) ignores these
    structure: int = _p(EQ22, "1", "control structure: 1 the paper's eq (22); 2 beyond the paper, an integral "
                        "sliding mode s = sigma + z on a stiffness-scaled, low-passed rate demand that keeps a "
                        "fraction lambda_v of eq (22)'s velocity term; 3 beyond the paper, structure 2 around a "
                        "reference model of the step with the rate scale g set by an on-line estimate of the load "
                        "stiffness k_e (README, docs/REPRODUCTION.md)", min=1, max=3)
    K_s: float = _p(15.0, "1/s", "structure 2: gain on the integral sliding variable s, rate demand "
                    "-gamma(sigma) - K_s s", min=0.0)
    lambda_v: float = _p(0.2, "1", "structure 2: the fraction lambda of eq (22)'s velocity term kept "
                         "(0: none, 1: all of it)", min=0.0, max=1.0)
    T_f: float = _p(0.008, "s", "structure 2: time constant of the first-order low-pass on the rate demand "
                    "(0: none)", min=0.0)
    n_f: int = _p(1, "1", "structures 2 and 3: the low-pass on the rate demand is n_f first-order stages of T_f "
                  "in series (2: a critically damped second-order filter, which attenuates the hydraulic mode "
                  "as the square of one stage)", min=1, max=4)
    k_e: float = _p(75e3, "N/m", "structures 2 and 3: the controller's nominal environment stiffness (Table 1), "
                    "which scales the rate demand by 1 + (1 - lambda_v) k_h / k_e (structure 3: the estimate's "
                    "start and fallback)", min=0.0, positive=True)
    F_d_rate_max: float = _p(2e4, "N/s", "structure 2: a change of F_d between samples faster than this is a jump, "
                             "taken by z (no feed-forward); a slower one is fed forward as the rate F_d' and left to "
                             "s (0: every change is a jump, no integral action on a ramp)", min=0.0)
    s_max: float = _p(250.0, "N", "structure 2: z is not integrated while |s| >= s_max and the integral would "
                      "drive s further out (0: no such limit), so a limit the controller cannot see (a spool "
                      "travel stop) does not wind s up. 250 N: a plant gain down to x0.4 needs about 210 N",
                      min=0.0)
    # --- the third control structure, beyond the paper (controller/adaptive.py, controller/stiffness.py);
    # structures 1 and 2 ignore these. The gains K_sigma, phi, K_s, lambda_v, T_f, s_max act on e = F - F_r.
    T_ref: float = _p(0.45, "s", "structure 3: the reference model's step response first reaches the step's final "
                      "value T_ref after the step", min=0.0, positive=True)
    zeta_ref: float = _p(0.7, "1", "structure 3: damping ratio of the second-order reference model "
                         "(0.7: 4.6 % overshoot)", min=0.05, max=0.95)
    T_ff: float = _p(0.085, "s", "structure 3: the reference model's rate is fed forward T_ff ahead, "
                     "F_r' + T_ff F_r'', for the valve's lateness (its lag, the low-pass T_f and the integral's; "
                     "0.085 s centres the valve lags 0-100 ms)", min=0.0)
    T_back: float = _p(0.1, "s", "structure 3: after a load change the reference model restarts from the "
                       "measured force and returns to F_d critically damped with this time constant",
                       min=0.0, positive=True)
    x_input: bool = _p(False, None, "structure 3: true, the stiffness estimate uses the position input x (a "
                       "position sensor connected); false (the default), the integral of the measured velocity v")
    restart: bool = _p(True, None, "structure 3: true, when the estimator finds that the load changed, the "
                       "reference model restarts from the measured force and s from 0")
    T_k: float = _p(0.02, "s", "structure 3: time constant of the low-pass on F, x and v before the stiffness fit "
                    "(0: none)", min=0.0)
    T_e: float = _p(0.3, "s", "structure 3: memory of the stiffness fit, spent only while the piston moves",
                    min=0.0, positive=True)
    v_min: float = _p(1e-3, "m/s", "structure 3: the fit takes a sample only while the low-passed |v| exceeds "
                      "v_min (at rest F and x say nothing of k_e)", min=0.0)
    x_min: float = _p(1e-4, "m", "structure 3: no estimate before the fit's weighted standard deviation of x "
                      "exceeds x_min (until then the last estimate, at first k_e, stands)", min=0.0, positive=True)
    fit_mass: bool = _p(True, None, "structure 3: true, the stiffness fit has the low-passed acceleration as a "
                        "regressor, F = k x + c v + m a + b, so the load's mass does not bias k on a transient; "
                        "false, F = k x + c v + b")
    e_reset: float = _p(100.0, "N", "structure 3: a residual of the fit above e_reset is a load change: the fit's "
                        "memory is dropped and starts again", min=0.0, positive=True)
    k_e_min: float = _p(5e3, "N/m", "structure 3: lower bound of the stiffness estimate", min=0.0, positive=True)
    k_e_max: float = _p(2e6, "N/m", "structure 3: upper bound of the stiffness estimate", min=0.0, positive=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter that is not finite, out of range or inconsistent."""
        check_fields(self)
        if self.reaching_law not in (CONSTANT, CONSTANT_PLUS_PROPORTIONAL, POWER):
            raise ValueError(f"reaching_law must be 1, 2 or 3 (got {self.reaching_law!r})")
        if self.gain_form not in (RATE_FORM, PRINTED_FORM):
            raise ValueError(f"gain_form must be 1 or 2 (got {self.gain_form!r})")
        if self.p_e >= self.p_s:
            raise ValueError(f"p_e must be below p_s (got p_e={self.p_e!r}, p_s={self.p_s!r})")
        if self.structure not in (EQ22, INTEGRAL, ADAPTIVE):
            raise ValueError(f"structure must be 1, 2 or 3 (got {self.structure!r})")
        if self.structure != EQ22 and self.gain_form != RATE_FORM:
            raise ValueError(f"structure {self.structure} works in rate form: gain_form must be 1 with "
                             f"structure {self.structure}")
        if self.k_e_min > self.k_e_max:
            raise ValueError(f"k_e_min must not exceed k_e_max (got {self.k_e_min!r} > {self.k_e_max!r})")
        if self.structure == ADAPTIVE and not self.k_e_min <= self.k_e <= self.k_e_max:
            raise ValueError(f"k_e must lie within [k_e_min, k_e_max] with structure 3 (got {self.k_e!r})")
