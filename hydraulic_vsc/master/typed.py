"""Typed variable access: FMI 2.0's Real, Integer, Boolean, Enumeration and String, FMI 3.0's Float32/64,
(U)Int8..64, Boolean, Enumeration and String; values parsed for a variable's type, and readers and writers
over preallocated ctypes arrays, made once and called at every exchange step.

The master records and connects numbers: Integers, Enumerations and Booleans (as 0/1) travel as Python
numbers in the stepping loop and the results; Strings are parameters only (fmpy's simulate_fmu records no
String outputs either). An FMI 3.0 array of numbers is seen as its elements (Element), `y[1]`, `y[2]`, ...,
each recorded, connected and set like a scalar; one get or set call serves all of an array's elements.
"""
import itertools
import math
import re
import weakref

# FMI 3.0's types -> the family the master treats them as (FMI 2.0's names are their own family)
FAMILY = {"Real": "Real", "Float32": "Real", "Float64": "Real", "Integer": "Integer", "Enumeration": "Enumeration",
          "Boolean": "Boolean", "String": "String",
          **{f"{u}Int{bits}": "Integer" for u in ("", "U") for bits in (8, 16, 32, 64)}}
NUMERIC = ("Real", "Integer", "Enumeration", "Boolean")   # the families that are connected and recorded
# The FMI 2.0 type names the master uses for FMI 3.0's Float64 and Int32 (the other FMI 3.0 names stay)
FMI3_AS_FMI2 = {"Float64": "Real", "Int32": "Integer"}
_FMI3_CALLS = {"Real": "Float64", "Integer": "Int32", "Enumeration": "Int64"}
_FMI2_CALLS = {"Enumeration": "Integer"}
# the values a whole-number type holds (ctypes wraps anything outside silently); FMI 2.0's Integer and FMI 3.0's
# Int32 are "Integer" here; an Enumeration carries its declared items, which the FMU's own type holds
RANGES = {"Integer": (-2**31, 2**31 - 1), "Enumeration": (-2**31, 2**31 - 1),
          **{f"Int{bits}": (-2**(bits - 1), 2**(bits - 1) - 1) for bits in (8, 16, 32, 64)},
          **{f"UInt{bits}": (0, 2**bits - 1) for bits in (8, 16, 32, 64)}}
FLOAT32_MAX = 3.4028234663852886e38
WARNING = 1   # fmi2Warning, fmi3Warning: a status above it is a failed call


WHOLE = re.compile(r"[+-]?[0-9]+$")


class Element:
    """One element of an FMI 3.0 array variable, named like FMI 3.0's structured names with 1-based indices
    (`y[2]`, `A[1,2]`), with the array's type, causality, variability, unit and bounds; `offset` is its
    place in the array's values (row-major, as fmi3Get/Set serialize them)."""
    dimensions = ()
    shape = ()

    def __init__(self, array, offset, name, start):
        self.array, self.offset, self.name, self.start = array, offset, name, start

    def __getattr__(self, key):   # everything else is the array's
        if key == "array":   # not set yet (a copy being made)
            raise AttributeError(key)
        return getattr(self.array, key)


def size(var):
    """The number of values of a variable: its elements for an array, else 1."""
    return math.prod(var.shape) if getattr(var, "dimensions", None) else 1


def elements(var, base=None):
    """The Elements of the array variable `var` in row-major order, named after `base` (default its name)."""
    starts = str(var.start).split() if var.start not in (None, "") else []
    starts = starts if len(starts) == size(var) else [None] * size(var)
    indices = itertools.product(*(range(1, n + 1) for n in var.shape))
    return [Element(var, k, f"{base or var.name}[{','.join(map(str, index))}]", start)
            for k, (index, start) in enumerate(zip(indices, starts))]


def number(text, var):
    """A start value (text from the model description, or None) as a number of the variable's family, 0 for
    None; whole numbers exact."""
    kind = family(var)
    if text is None or text == "":
        return 0.0 if kind == "Real" else 0
    if kind == "Boolean":
        return str(text).strip().lower() in ("true", "1")
    if kind in ("Integer", "Enumeration") and WHOLE.match(str(text).strip()):
        return int(str(text).strip())
    value = float(text)
    return value if kind == "Real" else int(value)


def family(var):
    """The variable's type family (Real, Integer, Enumeration, Boolean, String); "Array" for an FMI 3.0
    array variable, None for Binary or Clock: neither is recorded, connected or set."""
    return "Array" if getattr(var, "dimensions", None) else FAMILY.get(var.type)


def call_type(var, fmi3):
    """The type in the name of the FMI get/set function for the variable (fmi2GetInteger, fmi3SetInt64...)."""
    return (_FMI3_CALLS if fmi3 else _FMI2_CALLS).get(var.type, var.type)


def ctype(kind, fmi3):
    """The ctypes type of a value of the call type `kind`."""
    if fmi3:
        from fmpy import fmi3 as module
        return getattr(module, f"fmi3{kind}")
    from fmpy import fmi2 as module
    return getattr(module, f"fmi2{kind}")


def _enumeration_items(var):
    items = getattr(var.declaredType, "items", None) or []
    return {item.name: int(item.value) for item in items}


def _items_text(items):
    return ", ".join(f"{name} ({number})" for name, number in items.items())


def _out_of_range(value, var):
    """'Int8 (-128 to 127)' if `value` does not fit the variable's type, else None."""
    if var.type == "Float32":
        return f"Float32 (magnitude up to {FLOAT32_MAX:.8g})" if abs(value) > FLOAT32_MAX else None
    if var.type == "Enumeration" and _enumeration_items(var):
        return None   # its items are checked instead
    lo, hi = RANGES.get(var.type, (-math.inf, math.inf))
    return f"{var.type} ({lo} to {hi})" if not lo <= value <= hi else None


def parse_value(text_or_value, var, above=None):
    """Convert a value (a string from the command line, or a JSON value) to the variable's FMI type.

    Raises ValueError naming the variable, for a wrong type, a non-finite Real, a value outside the
    variable's declared min/max or not above `above` (an exclusive lower bound: FMU.strict), or an Enumeration
    value that is none of its items (by name or number).
    """
    name, v, kind = var.name, text_or_value, family(var)
    if kind == "String":
        if not isinstance(v, str):
            raise ValueError(f"{name} is String: give a string (got {v!r})")
        return v
    if kind == "Boolean":
        return _boolean(v, name)
    if kind == "Enumeration":
        items = _enumeration_items(var)
        if isinstance(v, str) and v.strip() in items:
            return items[v.strip()]
    if kind in ("Integer", "Enumeration"):
        value = _whole(v, var, kind)
    elif kind == "Real":
        value = _real(v, name)
    elif kind == "Array" and FAMILY.get(var.type) in NUMERIC:
        return _parse_array(v, var)
    else:
        raise ValueError(f"{name} has type {var.type}{' (an array)' if kind == 'Array' else ''}, which this "
                         f"master does not set")
    _check_range(value, v, var, kind, above)
    return value


def _boolean(v, name):
    if isinstance(v, bool):
        return v
    if isinstance(v, str) and v.strip().lower() in ("true", "1", "false", "0"):
        return v.strip().lower() in ("true", "1")
    if isinstance(v, (int, float)) and v in (0, 1):
        return bool(v)
    raise ValueError(f"{name} is Boolean: give true or false (got {v!r})")


def _whole(v, var, kind):
    """v as an Integer, or as an Enumeration's number (one of its items')."""
    try:
        if isinstance(v, bool) or (isinstance(v, float) and not v.is_integer()):
            raise ValueError
        value = int(v) if not isinstance(v, str) else int(v.strip())
    except (ValueError, TypeError, OverflowError):
        value = None
    items = _enumeration_items(var) if kind == "Enumeration" else None
    if items and value not in items.values():
        raise ValueError(f"{var.name} is an Enumeration of {_items_text(items)} (got {v!r})")
    if value is None:
        raise ValueError(f"{var.name} is {var.type}: give a whole number (got {v!r})")
    return value


def _real(v, name):
    try:
        if isinstance(v, bool):
            raise ValueError
        value = float(v)
    except (ValueError, TypeError):
        raise ValueError(f"{name} is Real: give a number (got {v!r})") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite (got {v!r})")
    return value


def _check_range(value, v, var, kind, above):
    """Raise ValueError unless `value` (given as v) fits its C type and the variable's min, max and `above`."""
    name = var.name
    wrong = _out_of_range(value, var)
    if wrong:
        raise ValueError(f"{name} is {wrong}: give a {'' if kind == 'Real' else 'whole '}number in that range "
                         f"(got {v!r})")
    if var.min is not None and value < _bound(var.min):
        raise ValueError(f"{name} must be >= {var.min} (got {v!r})")
    if var.max is not None and value > _bound(var.max):
        raise ValueError(f"{name} must be <= {var.max} (got {v!r})")
    if above is not None and not value > above:
        raise ValueError(f"{name} must be > {above:g} (got {v!r})")


def _parse_array(v, var):
    """A whole array's values, space-separated ("1 2", as fmpy's start_values and fmusim take them) or a
    list, each parsed for the element type."""
    texts = v.split() if isinstance(v, str) else list(v) if isinstance(v, (list, tuple)) else [v]
    if len(texts) != size(var):
        raise ValueError(f"{var.name} is an array of {size(var)} {var.type}: give {size(var)} values, "
                         f"space-separated (got {v!r})")
    return [parse_value(text, e) for text, e in zip(texts, elements(var))]


def _bound(text):
    """A declared min or max as a number: an int where it is written as a whole number, so that a 64-bit
    value is compared with it exactly (Python compares ints and floats exactly)."""
    return int(text) if WHOLE.match(str(text).strip()) else float(text)


def check_number(value, var):
    """A signal's value for the numeric input `var`: whole and within its type's range for Integer (and
    FMI 3.0's Int8..UInt64), one of the items for Enumeration, 0 or 1 for Boolean; ValueError otherwise."""
    kind = family(var)
    if kind == "Boolean" and value not in (0, 1):
        raise ValueError(f"is Boolean: its signal's values must be 0 or 1 (got {value!r})")
    if kind in ("Integer", "Enumeration") and not float(value).is_integer():
        raise ValueError(f"is {var.type}: its signal's values must be whole numbers (got {value!r})")
    items = _enumeration_items(var) if kind == "Enumeration" else None
    if items and int(value) not in items.values():
        raise ValueError(f"is an Enumeration of {_items_text(items)}: its signal's values must be among them "
                         f"(got {value!r})")
    wrong = _out_of_range(value, var) if kind in ("Integer", "Enumeration") else None
    if wrong:
        raise ValueError(f"is {wrong}: its signal's values must be in that range (got {value!r})")


def _groups(variables, fmi3):
    """[(call type, positions in `variables`)], one per call type, in the order first met."""
    groups = {}
    for i, var in enumerate(variables):
        groups.setdefault(call_type(var, fmi3), []).append(i)
    return list(groups.items())


def _layout(variables, positions):
    """(the variables whose value references the call takes, each once: an Element's array in its place,
    the offset of each position's value among the call's values, the number of values)."""
    wholes, offsets, count = {}, [], 0
    for i in positions:
        var = variables[i]
        whole = var.array if isinstance(var, Element) else var
        if id(whole) not in wholes:
            wholes[id(whole)] = (whole, count)
            count += size(whole)
        offsets.append(wholes[id(whole)][1] + (var.offset if isinstance(var, Element) else 0))
    return [w for w, _ in wholes.values()], offsets, count


# an instance's library, called holding Python's lock (a PyDLL costs about 60 us to make): it goes with the
# instance, whose library fmpy unloads when it is freed
_HELD = weakref.WeakKeyDictionary()


def prepared(slave, name, hold_gil=False):
    """The FMI function `name` of the slave's library as a bare ctypes function, for the calls of every exchange
    step: its arguments are given as ready-made ctypes objects (no conversion per call) and its status is
    returned, not checked (the caller checks it: fmpy's per-call logging and check are left out). A function
    object of its own: fmpy's, with its argument types, stays as it was. hold_gil: called without releasing
    Python's lock, for a binary that would take it back at once (pythonfmu's: 0.7 us a call saved here)."""
    from ctypes import PyDLL, c_int
    if hold_gil and slave not in _HELD:
        _HELD[slave] = PyDLL(None, handle=slave.dll._handle)
    function = (_HELD[slave] if hold_gil else slave.dll)[name]
    function.restype = c_int
    return function


def _calls(slave, variables, fmi3, direction, hold_gil=False):
    """For each call type: (positions, the arguments of its prepared FMI call, the function, the values array,
    converter of a Python number to the array's type or None, offset of each position's value in the array
    or None where they are the positions' order)."""
    calls = []
    for kind, positions in _groups(variables, fmi3):
        wholes, offsets, count = _layout(variables, positions)
        function, args, values = _call(slave, direction, kind, [w.valueReference for w in wholes], count, fmi3,
                                       hold_gil)
        convert = None if kind in ("Real", "Float64", "Float32") else bool if kind == "Boolean" and fmi3 else int
        calls.append((positions, args, function, values, convert, None if offsets == list(range(count)) else offsets))
    return calls


def _call(slave, direction, kind, vrs, count, fmi3, hold_gil):
    """(the prepared FMI function {direction}{kind}, its arguments for the value references `vrs`, the array
    of their `count` values that the arguments hold)."""
    from ctypes import c_size_t, c_void_p
    from fmpy.fmi2 import fmi2ValueReference   # the same C type as fmi3ValueReference
    values = (ctype(kind, fmi3) * count)()
    args = (c_void_p(slave.component), (fmi2ValueReference * len(vrs))(*vrs), c_size_t(len(vrs)), values,
            *((c_size_t(count),) if fmi3 else ()))
    return prepared(slave, f"fmi{3 if fmi3 else 2}{direction}{kind}", hold_gil), args, values


def setter(slave, kind, vrs, count, fmi3, hold_gil=False):
    """A function taking the `count` values of the value references `vrs` (an array's all) and making the FMI call
    set{kind} (a call type: Real, Int8, Boolean...) with them, as fmpy's method of that name makes it: the values
    converted by ctypes to the same C type; its status returned, not checked."""
    function, args, values = _call(slave, "Set", kind, vrs, count, fmi3, hold_gil)

    def put(new):
        values[:] = new
        return function(*args)
    return put


def real_call(slave, variables, fmi3, direction):
    """(the FMI function, its instance, value references, values array) of one call getting or setting
    `variables` if they are all Real (Float64) scalars, in their order; None otherwise. The stepping loop's C
    exchanges (master.native) take only those."""
    from ctypes import c_double
    calls = _calls(slave, variables, fmi3, direction)
    if len(calls) != 1 or calls[0][5] is not None:
        return None
    _, args, function, values, _, _ = calls[0]
    if values._type_ is not c_double or not len(args[1]) == len(values) == len(variables):
        return None
    return function, args[0], args[1], values


def reader(slave, variables, fmi3, failed, hold_gil=False):
    """A function of no arguments returning the current values of `variables` (model variables of numeric
    types, Elements of arrays) as a list in their order: one FMI call per type. failed(status) is called (and
    raises) when a call returns a status worse than warning."""
    calls = _calls(slave, variables, fmi3, "Get", hold_gil)
    if len(calls) == 1 and calls[0][5] is None:   # the common case: no reordering
        _, args, get, values, _, _ = calls[0]

        def read_one_type():
            status = get(*args)
            if status > WARNING:
                failed(status)
            return values[:]
        return read_one_type
    out = [0] * len(variables)

    def read():
        for positions, args, get, values, _, offsets in calls:
            status = get(*args)
            if status > WARNING:
                failed(status)
            for i, v in zip(positions, values if offsets is None else [values[o] for o in offsets]):
                out[i] = v
        return list(out)
    return read


def writer(slave, variables, fmi3, failed, hold_gil=False, held=None):
    """A function taking a sequence of numbers for `variables` (in their order) and setting them: one FMI
    call per type, Integers and Booleans converted to their C types; failed as for reader. An array's
    elements that are not among `variables` keep the values `held` gives ({value reference: list of the
    array's values})."""
    calls = _calls(slave, variables, fmi3, "Set", hold_gil)
    if len(calls) == 1 and calls[0][4] is None and calls[0][5] is None:   # all Real, in order
        _, args, put, values, _, _ = calls[0]

        def write_reals(new):
            values[:] = new
            status = put(*args)
            if status > WARNING:
                failed(status)
        return write_reals
    for positions, _, _, values, _, offsets in calls:   # the array elements no position writes
        if offsets is not None:
            wholes = _layout(variables, positions)[0]
            values[:] = [v for w in wholes for v in (held or {}).get(w.valueReference, [0] * size(w))]

    def write(new):
        for positions, args, put, values, convert, offsets in calls:
            if offsets is None:
                values[:] = [new[i] if convert is None else convert(new[i]) for i in positions]
            else:
                for i, o in zip(positions, offsets):
                    values[o] = new[i] if convert is None else convert(new[i])
            status = put(*args)
            if status > WARNING:
                failed(status)
    return write
