"""Physics of the electro-hydraulic actuator (eqs 1-6, Table 1), independent of FMI."""
from .model import (DEFAULT_TOLERANCE, DESCRIPTION, OUTPUTS, HydraulicActuator, derivatives, flows, force, kernel,
                    rhs_of, signed_root, spool_target)
from .parameters import PlantParameters
from .sensor import Sensor, SensorParameters, quantise

__all__ = ["DEFAULT_TOLERANCE", "DESCRIPTION", "OUTPUTS", "HydraulicActuator", "PlantParameters", "Sensor",
           "SensorParameters", "derivatives", "flows", "force", "kernel", "quantise", "rhs_of", "signed_root",
           "spool_target"]
