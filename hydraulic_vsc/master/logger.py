"""The one set of FMI 2.0 callbacks of this process, and the live instances its logger dispatches to."""
from ctypes import byref

INSTANCES = {}   # instance name -> FMU, for the logger
_CALLBACKS = []


def callbacks():
    """The one set of FMI callbacks of this process.

    fmpy's logger proxy formats the FMUs' printf-style messages through a single global function
    pointer, so every FMU shares one logger, which dispatches on the instance name.
    """
    if not _CALLBACKS:
        from fmpy.fmi1 import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        def logger(component, instance_name, status, category, message):
            fmu = INSTANCES.get(instance_name.decode("utf-8", "replace") if instance_name else "")
            if fmu is not None:
                fmu._receive(status, message.decode("utf-8", "replace") if message else "")

        functions = fmi2CallbackFunctions()
        functions.logger = fmi2CallbackLoggerTYPE(logger)
        functions.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        functions.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(functions))
        _CALLBACKS.append(functions)  # ctypes callbacks must outlive every instance
    return _CALLBACKS[0]
