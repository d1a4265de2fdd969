"""A guard against the Fatal path of pythonfmu's and pythonfmu3's binaries (both editions, fmi2 and fmi3).

On an exception in a callback, the wrapper's PySlaveInstance releases the slave, its class and its log
queue in its exception handler and again when the instance is freed (cleanPyObject runs twice and keeps
the pointers), leaving dangling objects that crash the host's garbage collector later (seen in a core
dump: a VSCForceController instance with a freed attribute; and the FMI 3.0 plant segfaults at exit
after eight failed instantiations without the guard). One extra reference each, taken once per
exception, keeps them alive: a small leak per failed instance.
"""
import ctypes
import functools
import inspect


def keep(slave, error):
    """Take the extra references of the module's docstring, once per exception."""
    if not getattr(error, "_hvsc_kept", False):  # nested guarded calls take the references once
        for obj in (slave, type(slave), slave.log_queue):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
        error._hvsc_kept = True


def survive_fatal(method):
    """method, guarded. Those of one or two arguments (the FMI calls of every step: get, set, do_step) take them
    as such: CPython 3.11 runs a call of fixed arguments in the caller's frame loop, one through *args not."""
    code = getattr(method, "__code__", None)
    fixed = code is not None and not (code.co_flags & (inspect.CO_VARARGS | inspect.CO_VARKEYWORDS)
                                      or method.__defaults__ or code.co_kwonlyargcount)
    if fixed and code.co_argcount == 2:
        def guarded(self, a):
            try:
                return method(self, a)
            except BaseException as e:
                keep(self, e)
                raise
    elif fixed and code.co_argcount == 3:
        def guarded(self, a, b):
            try:
                return method(self, a, b)
            except BaseException as e:
                keep(self, e)
                raise
    else:
        def guarded(self, *args):
            try:
                return method(self, *args)
            except BaseException as e:
                keep(self, e)
                raise
    return functools.wraps(method)(guarded)


def guard(cls, names):
    """Wrap the callbacks `names` of cls, its own or inherited, in survive_fatal."""
    for name in names:
        method = getattr(cls, name, None)
        if method is not None:
            setattr(cls, name, survive_fatal(method))
