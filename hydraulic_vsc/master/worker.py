"""The worker process of an isolated FMU (master.isolated): it loads the FMU and serves the master's calls
over the pipe whose file descriptor is its argument: python -m hydraulic_vsc.master.worker FD."""
import signal
import sys
from multiprocessing.connection import Connection

from .errors import CosimError, Terminated
from .fmu import FMU

# What the master asks of a worker after "start"; "use" calls one of the accessors the worker made (reader,
# writer, stepper).
REQUESTS = ("instantiate", "enter_initialization", "call", "set", "reader", "writer", "stepper", "use",
            "free")


def _die_with_master():
    """On Linux, have the kernel kill this worker when the master dies, even while its FMU hangs in a call
    (a worker waiting for a request notices a dead master by itself: its pipe closes)."""
    if sys.platform.startswith("linux"):
        import ctypes
        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def serve(conn):
    """The worker: one FMU, its calls taken from `conn` until "free" or until the master goes away."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C reaches the whole process group: the master decides
    _die_with_master()
    _, args, _ = conn.recv()   # "start": the FMU's path, instance name, verbosity and name map
    try:
        fmu = FMU(*args)
    except CosimError as e:
        conn.send((False, str(e), []))
        return
    conn.send((True, None, []))
    instance = fmu.instance
    accessors, sent = [], 0
    while True:
        try:
            what, args, kwargs = conn.recv()
        except (EOFError, OSError):   # the master is gone
            fmu.free()
            return
        try:
            if what not in REQUESTS:
                raise CosimError(f"{instance}: the worker does not know the request {what!r}")
            if what in ("reader", "writer", "stepper"):
                accessors.append(getattr(fmu, what)(*args))
                reply = (True, len(accessors) - 1)
            elif what == "use":
                reply = (True, accessors[args[0]](*args[1:]))
            else:
                reply = (True, getattr(fmu, what)(*args, **kwargs))
        except Terminated as e:   # not a failure: the stepper's answer is the time the FMU ended at
            reply = (True, e.time)
        except CosimError as e:
            reply = (False, str(e))
        except Exception as e:   # a bug on this side of the pipe: report it, the master frees the worker
            reply = (False, f"{instance}: {what} failed in the FMU's worker process: {e!r}")
        conn.send(reply + (fmu.log[sent:],))
        sent = len(fmu.log)
        if what == "free":
            return



if __name__ == "__main__":
    serve(Connection(int(sys.argv[1])))
