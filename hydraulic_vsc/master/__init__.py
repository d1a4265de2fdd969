"""A generic fixed-step FMI 2.0 and 3.0 co-simulation master on fmpy: FMUs, connections, signals, results."""
from .cosim import COUPLINGS, CoSimulation, split
from .errors import CosimError, did_you_mean
from .fmu import FMU
from .results import Interrupted, Results, RunFailed, request_stop, stop_requested
from .settings import check_time_grid
from .typed import parse_value

__all__ = ["COUPLINGS", "CoSimulation", "CosimError", "FMU", "did_you_mean", "Interrupted", "Results", "RunFailed", "check_time_grid",
           "parse_value", "request_stop", "split", "stop_requested"]
