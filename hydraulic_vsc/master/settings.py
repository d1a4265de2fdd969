"""The checks of a run's settings made before any FMU is touched: the time grid and the algebraic loops'
tolerances (a sweep makes them for every point before its first run)."""
import math

from .errors import CosimError


def check_time_grid(step, start_time, stop_time):
    """Number of exchange steps; CosimError for a step <= 0, non-finite times or stop <= start."""
    for label, value in (("step", step), ("start time", start_time), ("stop time", stop_time)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise CosimError(f"{label} must be a finite number (got {value!r})")
    if step <= 0:
        raise CosimError(f"step must be > 0 (got {step!r})")
    if stop_time <= start_time:
        raise CosimError(f"stop time {stop_time!r} must be after start time {start_time!r}")
    n = math.floor((stop_time - start_time) / step + 1e-9)
    if n < 1:
        raise CosimError(f"step {step!r} is longer than the simulated span {stop_time - start_time!r}")
    if n > 50_000_000:
        raise CosimError(f"{n} exchange steps is more than this master records; use a larger step")
    return n


def check_loop_settings(tolerance, loop_tolerance, loop_passes):
    """CosimError for a tolerance that is not a positive finite number, or passes that are not >= 1."""
    for label, value in (("tolerance", tolerance), ("loop tolerance", loop_tolerance)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not 0 < value < math.inf):
            raise CosimError(f"the {label} must be a positive number (got {value!r})")
    if isinstance(loop_passes, bool) or not isinstance(loop_passes, int) or loop_passes < 1:
        raise CosimError(f"the loop's passes must be a whole number >= 1 (got {loop_passes!r})")
