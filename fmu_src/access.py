"""The FMI calls that read and write a slave's floating-point variables (FMI 2.0 Real, FMI 3.0 Float64), for
both editions, served from tables of the getters and setters made as each variable is registered.

pythonfmu's get_real and set_real (pythonfmu3's get_float64 and set_float64) look the variable up, test its
type (isinstance over an ABC) and read its getter or setter for every value of every call: about a third of
what a call costs in Python, several times a step. These keep what pythonfmu's do: a value is read through
its getter and float(), set through its setter as it comes; a value reference of another type raises their
TypeError, an unknown one KeyError, at that reference, after the values before it. The getters and setters
are read once, when the variable is registered (the wrappers never change them later).
"""


def refusal(vr, type_name):
    """The table's entry for a value reference of another type: it raises pythonfmu's TypeError."""
    message = f"Variable with valueReference={vr} is not of type {type_name}!"

    def refuse(*value):
        raise TypeError(message)
    return refuse


class FloatTables:
    """Mixed in between an edition and pythonfmu's slave class; the edition names its floating-point variable
    class (FLOAT, FLOAT_NAME) and makes get_floats and set_floats its FMI calls."""
    FLOAT = FLOAT_NAME = None

    def __init__(self, **kwargs):
        self._getters, self._setters = {}, {}   # value reference -> getter, setter (or a refusal)
        super().__init__(**kwargs)

    def register_variable(self, var, *args, **kwargs):
        super().register_variable(var, *args, **kwargs)
        vr = var.value_reference
        if not isinstance(var, self.FLOAT):
            self._getters[vr] = self._setters[vr] = refusal(vr, self.FLOAT_NAME)
        elif getattr(var, "dimensions", None):   # pythonfmu3 reads an array as several values
            raise ValueError(f"{var.name}: the project's editions declare scalar variables only")
        else:
            self._getters[vr], self._setters[vr] = var.getter, var.setter

    def get_floats(self, vrs):
        """The values of the floating-point variables vrs (the edition's get_real or get_float64)."""
        getters = self._getters
        values = []
        for vr in vrs:   # a loop, not a list comprehension: on CPython 3.11 that is a function made and called
            values.append(float(getters[vr]()))
        return values

    def set_floats(self, vrs, values):
        """Set the floating-point variables vrs to values (the edition's set_real or set_float64)."""
        setters = self._setters
        for vr, value in zip(vrs, values):
            setters[vr](value)
