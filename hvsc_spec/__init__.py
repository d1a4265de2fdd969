"""Parameter tables with units and admissible ranges, shared by the plant and the controller.

A parameter is a dataclass field whose metadata carries its unit, description and range, so the
FMUs' model descriptions and the checks at initialization read from one table.
"""
from dataclasses import field, fields

__all__ = ["PSI", "param", "check_fields"]

PSI = 6894.757293168  # Pa per psi


def param(default, unit, description, min=None, max=None, positive=False):
    """A parameter field; `positive` means strictly greater than `min` (FMI's min is inclusive)."""
    return field(default=default, metadata=dict(unit=unit, description=description,
                                                min=min, max=max, positive=positive))


def check_fields(obj) -> None:
    """Raise ValueError naming the first field that is not finite or lies outside its range."""
    for f in fields(obj):
        value = getattr(obj, f.name)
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
