"""A generic fixed-step FMI 2.0 co-simulation master on fmpy: FMUs, connections, signals, results."""
from .cosim import COUPLINGS, CoSimulation, Results, RunFailed, check_time_grid, split
from .errors import CosimError
from .fmu import FMU, parse_value

__all__ = ["COUPLINGS", "CoSimulation", "CosimError", "FMU", "Results", "RunFailed", "check_time_grid",
           "parse_value", "split"]
