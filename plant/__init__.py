"""Physics of the electro-hydraulic actuator (eqs 1-6, Table 1), independent of FMI."""
from .model import (DEFAULT_TOLERANCE, DESCRIPTION, OUTPUTS, HydraulicActuator, derivatives, flows, force, rhs_of,
                    signed_root)
from .parameters import PlantParameters

__all__ = ["DEFAULT_TOLERANCE", "DESCRIPTION", "OUTPUTS", "HydraulicActuator", "PlantParameters", "derivatives",
           "flows", "force", "rhs_of", "signed_root"]
