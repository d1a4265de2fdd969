"""What a wrapper makes of its declarations, made once per class and copied after.

pythonfmu and pythonfmu3 make a new Python object at every fmi2Reset / fmi3Reset, and a sweep's worker resets
its instances before each run: making the ninety-odd declarations and variables of the plant and the controller
again was about half of a sweep run's fixed cost. The n-th thing of a kind (a declaration, a variable) that an
instance makes from the same arguments as the n-th of the first instance of its class is that one (a
Declaration is a tuple, never changed) or a copy of it (a variable: pythonfmu's variables keep their state in
plain attributes and dicts, which the copy has its own of); other arguments make it anew.
"""
_MADE = {}   # (class, kind, n) -> (the arguments, what was made of them)


def once(owner, kind, n, make, *arguments):
    """What make(*arguments) makes, made once for owner's class, kind, n and these arguments (compared with ==)."""
    key = (type(owner), kind, n)
    made = _MADE.get(key)
    if made is None or made[0] != arguments:
        made = _MADE[key] = (arguments, make(*arguments))
    return made[1]


def copy_of(variable):
    """A copy of a pythonfmu (or pythonfmu3) variable that shares no mutable state with it."""
    copy = object.__new__(type(variable))
    state = copy.__dict__
    state.update(variable.__dict__)
    for name, value in state.items():
        if value.__class__ is dict:
            state[name] = value.copy()
    return copy


def register(slave, make, d, start, getter, setter):
    """Register with the slave the variable make(d, start) (once per class, copied), with its getter and setter."""
    variable = copy_of(once(slave, "variable", len(slave.vars), make, d, start))
    variable.getter, variable.setter = getter, setter
    slave.register_variable(variable)
