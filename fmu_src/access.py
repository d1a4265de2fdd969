"""The FMI calls that read and write a slave's floating-point variables (FMI 2.0 Real, FMI 3.0 Float64), for
both editions, served from tables of the getters and setters made as each variable is registered.

pythonfmu's get_real and set_real (pythonfmu3's get_float64 and set_float64) look the variable up, test its
type (isinstance over an ABC) and read its getter or setter for every value of every call: about a third of
what a call costs in Python, several times a step. These keep what pythonfmu's do: a value is read through
its getter and float() (the sequences of Entry outputs hold floats already), set through its setter as it
comes; a value reference of another type raises their
TypeError, an unknown one KeyError, at that reference, after the values before it. The getters and setters
are read once, when the variable is registered (the wrappers never change them later).

A master asks for the same few sets of variables at every step. The call of a set of two or more is made
once and kept (by its value references): where every variable of the set is an Entry of one sequence (outputs,
which the sequence holds as floats) or a Slot of one list (inputs), it reads or writes them all at once,
without a Python call per value. A call of one value goes to its getter or setter straight away.
"""
from operator import itemgetter

from .guard import keep

KEPT = 64   # the sets of value references whose calls a slave keeps (a host asks for a few, each many times)


class Entry:
    """The getter of an output held as item `index` of the sequence of floats fetch() returns (the same
    `fetch` object for every output of that sequence)."""
    __slots__ = ("fetch", "index")

    def __init__(self, fetch, index):
        self.fetch, self.index = fetch, index

    def __call__(self):
        return self.fetch()[self.index]


class Slot:
    """The setter of an input held as item `index` of the list `store` (get, its getter); a set drops the
    attribute `derived` of `owner` (what the wrapper made of the inputs), to be made anew."""
    __slots__ = ("store", "index", "owner", "derived")

    def __init__(self, store, index, owner, derived):
        self.store, self.index, self.owner, self.derived = store, index, owner, derived

    def __call__(self, value):
        self.store[self.index] = value
        setattr(self.owner, self.derived, None)

    def get(self):
        """The input's value (its getter)."""
        return self.store[self.index]


def refusal(vr, type_name):
    """The table's entry for a value reference of another type: it raises pythonfmu's TypeError."""
    message = f"Variable with valueReference={vr} is not of type {type_name}!"

    def refuse(*value):
        raise TypeError(message)
    return refuse


def missing(vr):
    """What a call takes for a value reference the slave does not have: it raises pythonfmu's KeyError (a new
    one each time: the guard marks the exceptions it has kept references for)."""
    def refuse(*value):
        raise KeyError(vr)
    return refuse


def _entries(table, key):
    """The table's getters or setters of the value references `key`, where one is missing what raises it."""
    return [table[vr] if vr in table else missing(vr) for vr in key]


def _alike(calls, kind, keys):
    """The first of calls if every one is a `kind` whose attributes `keys` are the same objects as the first's
    (one sequence, one store), else None."""
    first = calls[0] if calls else None
    if first.__class__ is not kind:
        return None
    for call in calls:
        if call.__class__ is not kind or any(getattr(call, k) is not getattr(first, k) for k in keys):
            return None
    return first


def _read_entries(fetch, indices):
    """A read of the items `indices` (two or more) of fetch()'s sequence, with one fetch."""
    pick = itemgetter(*indices)
    return lambda: list(pick(fetch()))


def _write_slots(first, indices):
    """A write of the items `indices` of first's store (all Slots of one store, owner and derived)."""
    store, owner, derived, n = first.store, first.owner, first.derived, len(indices)
    start = indices[0]
    contiguous = indices == list(range(start, start + n))

    def write(values):
        if contiguous and len(values) == n:
            store[start:start + n] = values
        else:
            for i, value in zip(indices, values):
                store[i] = value
        setattr(owner, derived, None)
    return write


def _read_each(getters):
    """A read of one value per getter, each through its getter and float()."""
    def read():
        values = []
        for getter in getters:   # a loop, not a list comprehension: on CPython 3.11 that is a function made and called
            values.append(float(getter()))
        return values
    return read


def _write_each(setters):
    """A write of one value per setter, through it."""
    def write(values):
        for setter, value in zip(setters, values):
            setter(value)
    return write


class FloatTables:
    """Mixed in between an edition and pythonfmu's slave class; the edition names its floating-point variable
    class (FLOAT, FLOAT_NAME) and makes get_floats and set_floats its FMI calls. They guard themselves (the
    guard's survive_fatal, inline: they are called several times a step, and a wrapper's call is a frame)."""
    FLOAT = FLOAT_NAME = None
    ARRAYS = False   # whether the variables have dimensions (pythonfmu3's)

    def __init__(self, **kwargs):
        self._getters, self._setters = {}, {}   # value reference -> getter, setter (or a refusal)
        self._reads, self._writes = {}, {}      # tuple of value references -> the call made for them
        super().__init__(**kwargs)

    def register_variable(self, var, *args, **kwargs):
        super().register_variable(var, *args, **kwargs)
        vr = var.value_reference
        if not isinstance(var, self.FLOAT):
            self._getters[vr] = self._setters[vr] = refusal(vr, self.FLOAT_NAME)
        elif self.ARRAYS and var.dimensions:   # pythonfmu3 reads an array as several values
            raise ValueError(f"{var.name}: the project's editions declare scalar variables only")
        else:
            self._getters[vr], self._setters[vr] = var.getter, var.setter

    def get_floats(self, vrs):
        """The values of the floating-point variables vrs (the edition's get_real or get_float64)."""
        try:
            if len(vrs) == 1:   # one value: its getter, with no set of references to look up
                return [float(self._getters[vrs[0]]())]
            key = tuple(vrs)
            read = self._reads.get(key) or self._reader(key)
            return read()
        except BaseException as e:
            keep(self, e)
            raise

    def _reader(self, key):
        getters = _entries(self._getters, key)
        first = _alike(getters, Entry, ("fetch",))
        read = _read_each(getters) if first is None else _read_entries(first.fetch, [g.index for g in getters])
        if len(self._reads) < KEPT:
            self._reads[key] = read
        return read

    def set_floats(self, vrs, values):
        """Set the floating-point variables vrs to values (the edition's set_real or set_float64)."""
        try:
            if len(vrs) == 1 == len(values):
                self._setters[vrs[0]](values[0])
                return
            key = tuple(vrs)
            write = self._writes.get(key) or self._writer(key)
            write(values)
        except BaseException as e:
            keep(self, e)
            raise

    def _writer(self, key):
        setters = _entries(self._setters, key)
        first = _alike(setters, Slot, ("store", "owner", "derived"))
        write = _write_each(setters) if first is None else _write_slots(first, [s.index for s in setters])
        if len(self._writes) < KEPT:
            self._writes[key] = write
        return write
