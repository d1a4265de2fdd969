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


def survive_fatal(method):
    @functools.wraps(method)
    def guarded(self, *args):
        try:
            return method(self, *args)
        except BaseException as e:
            if not getattr(e, "_hvsc_kept", False):  # nested guarded calls take the references once
                for obj in (self, type(self), self.log_queue):
                    ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))
                e._hvsc_kept = True
            raise
    return guarded


def guard(cls, names):
    """Wrap the callbacks `names` of cls, its own or inherited, in survive_fatal."""
    for name in names:
        method = getattr(cls, name, None)
        if method is not None:
            setattr(cls, name, survive_fatal(method))
