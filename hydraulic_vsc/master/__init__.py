"""A generic fixed-step FMI 2.0 and 3.0 co-simulation master on fmpy: FMUs, connections, signals, results."""
from .cosim import (COUPLINGS, CoSimulation, Interrupted, Results, RunFailed, check_time_grid, request_stop,
                    split, stop_requested)
from .errors import CosimError
from .fmu import FMU, parse_value

__all__ = ["COUPLINGS", "CoSimulation", "CosimError", "FMU", "Interrupted", "Results", "RunFailed", "check_time_grid",
           "parse_value", "request_stop", "split", "stop_requested"]
