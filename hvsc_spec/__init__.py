"""Parameter tables with units and admissible ranges, shared by the plant and the controller.

A parameter is a dataclass field whose metadata carries its unit, description and range, so the
FMUs' model descriptions and the checks at initialization read from one table.
"""
from dataclasses import field, fields

__all__ = ["PSI", "BASE_UNITS", "param", "check_fields"]

PSI = 6894.757293168  # Pa per psi
# The units the project's FMUs use, as exponents of SI base units (an FMI BaseUnit).
BASE_UNITS = {"N": dict(kg=1, m=1, s=-2), "Pa": dict(kg=1, m=-1, s=-2), "m": dict(m=1), "m/s": dict(m=1, s=-1),
              "s": dict(s=1), "kg": dict(kg=1), "m2": dict(m=2), "m3": dict(m=3), "kg/m3": dict(kg=1, m=-3),
              "N/m": dict(kg=1, s=-2), "N.s/m": dict(kg=1, s=-1),
              "1/s": dict(s=-1)}


def param(default, unit, description, min=None, max=None, positive=False):
    """A parameter field; `positive` means strictly greater than `min` (FMI's min is inclusive)."""
    return field(default=default, metadata=dict(unit=unit, description=description,
                                                min=min, max=max, positive=positive))


def check_fields(obj) -> None:
    """Raise ValueError naming the first field that is not finite or lies outside its range."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if isinstance(f.default, bool):   # a switch
            if not isinstance(value, bool):
                raise ValueError(f"{f.name} must be true or false (got {value!r})")
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{f.name} must be a number (got {value!r})")
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"{f.name} must be finite (got {value!r})")
        lo, hi = f.metadata.get("min"), f.metadata.get("max")
        positive = f.metadata.get("positive")
        if lo is not None and (value < lo or (positive and value == lo)):
            raise ValueError(f"{f.name} must be {'>' if positive else '>='} {lo:g} (got {value!r})")
        if hi is not None and value > hi:
            raise ValueError(f"{f.name} must be <= {hi:g} (got {value!r})")
