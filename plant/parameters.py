"""Parameters of the electro-hydraulic actuator, named and valued as in Table 1 of the paper.

Each field carries its unit, description and admissible range (..hvsc_spec), read by the FMU's
model description and by the checks at initialization.
"""
from dataclasses import dataclass

from ..hvsc_spec import PSI, check_fields, param as _p


@dataclass
class PlantParameters:
    k_sp: float = _p(12e-5, "m", "servo valve spool position gain: spool travel per unit of valve command u "
                     "(Table 1 prints m/Kg)", min=0.0, positive=True)
    tau: float = _p(0.035, "s", "servo valve time constant, eq (1)", min=0.0, positive=True)
    m_a: float = _p(12.0, "kg", "total mass of piston, rod and load", min=0.0, positive=True)
    d: float = _p(1000.0, "N.s/m", "viscous damping coefficient", min=0.0)
    C_d: float = _p(0.61, "1", "servo valve coefficient of discharge", min=0.0, max=1.0, positive=True)
    w: float = _p(2.75e-2, "m", "servo valve orifice area gradient", min=0.0, positive=True)
    A_i: float = _p(6.33e-4, "m2", "piston area, inlet chamber", min=0.0, positive=True)
    A_o: float = _p(6.33e-4, "m2", "piston area, outlet chamber", min=0.0, positive=True)
    V_i: float = _p(0.33e-4, "m3", "volume of the inlet chamber (constant, small displacements)",
                    min=0.0, positive=True)
    V_o: float = _p(0.33e-4, "m3", "volume of the outlet chamber (constant, small displacements)",
                    min=0.0, positive=True)
    beta: float = _p(689e6, "Pa", "effective bulk modulus of the hydraulic fluid", min=0.0, positive=True)
    rho: float = _p(847.0, "kg/m3", "hydraulic fluid density", min=0.0, positive=True)
    x_sp_max: float = _p(1.2e-3, "m", "spool travel limit: |x_sp| <= x_sp_max (1.2 mm, the travel of the "
                         "controller's u_max = 10; a worn or blocked valve saturates lower)", min=0.0, positive=True)
    k_e: float = _p(75e3, "N/m", "environment (load spring) stiffness", min=0.0)
    x_e: float = _p(0.0, "m", "location of the environment")
    p_s: float = _p(2650 * PSI, "Pa", "supply pressure (2650 psi)", min=0.0, positive=True)
    p_e: float = _p(0.0, "Pa", "return (exhaust) pressure; pressures are gauge, 0 is atmospheric", min=0.0)
    p_cav: float = _p(-1e5, "Pa", "cavitation pressure (gauge, about vacuum): a chamber's pressure does not "
                      "fall below it; the oil's vapour volume is not modelled; at most p_e", max=0.0)
    dp_lam: float = _p(1e4, "Pa", "pressure drop below which the orifice law is regularised to a laminar "
                       "(linear) one, so that the flow stays smooth where sqrt(dp) has infinite slope",
                       min=0.0, positive=True)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter that is not finite or out of its range."""
        check_fields(self)
        if self.p_e >= self.p_s:
            raise ValueError(f"p_e must be below p_s (got p_e={self.p_e!r}, p_s={self.p_s!r})")
        if self.p_cav > self.p_e:   # p_cav = p_e: no chamber falls below the return pressure
            raise ValueError(f"p_cav must not exceed p_e (got p_cav={self.p_cav!r}, p_e={self.p_e!r})")
