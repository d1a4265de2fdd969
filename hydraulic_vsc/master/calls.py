"""An FMU's FMI calls as the stepping loop makes them: prepared ctypes functions over ready-made arrays, their
status checked by the master (master.fmu's FMU has them; master.native calls the same functions from C)."""
from . import typed
from .errors import CosimError, Terminated

STATUS = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"]
DISCARD, ERROR = 2, 3


class PreparedCalls:
    """Mixed into FMU, whose instance (`_slave`), variables, `fmi3`, `python`, `instance`, `accessors` and
    `_last_log` these use."""

    def reader(self, names):
        """A function of no arguments returning the current values of the numeric variables `names` (a list,
        Booleans as 0/1); its ctypes arrays are made once, and kept for the instance's next runs (a reset keeps
        the instance): the reader is called at every exchange step."""
        key = ("get", *names)
        if key not in self.accessors:
            self.accessors[key] = typed.reader(self._slave, [self.variables[x] for x in names], self.fmi3,
                                               self.failure("get"), self.python)
        return self.accessors[key]

    def writer(self, names):
        """A function taking a sequence of numbers for the variables `names`. Of scalars only, it is kept for the
        instance's next runs, as a reader is (it writes all its values at every call); with an array or an
        element of one it is made anew each run: the elements it does not write get the values held when it is
        made."""
        key = ("set", *names)
        if key in self.accessors:
            return self.accessors[key]
        variables = [self.variables[x] for x in names]
        write = typed.writer(self._slave, variables, self.fmi3, self.failure("set"), self.python, self._held)
        if not any(isinstance(v, typed.Element) or typed.family(v) == "Array" for v in variables):
            self.accessors[key] = write
        return write

    def put(self, kind, vrs, values, time=None):
        """fmpy's set{kind}(vrs, values) through a prepared call kept for the instance (typed.setter: the same C
        types, the values converted by ctypes as fmpy's method converts them), its failure raised as call's."""
        key = ("put", kind, tuple(vrs), len(values))
        if key not in self.accessors:
            self.accessors[key] = typed.setter(self._slave, kind, vrs, len(values), self.fmi3, self.python)
        since = len(self.log)
        status = self.accessors[key](values)
        if status > typed.WARNING:
            raise self.failed_call(f"set{kind}", status, time, since)

    def real_call(self, names, direction):
        """The one call that gets ("Get") or sets ("Set") the Real variables `names`, as typed.real_call."""
        return typed.real_call(self._slave, [self.variables[x] for x in names], self.fmi3, direction)

    @property
    def component(self):
        """The instance's address (fmi2Component, fmi3Instance), for master.native."""
        return self._slave.component

    def step_call(self):
        """(the FMU's doStep function, its instance), for master.native."""
        return typed.prepared(self._slave, f"fmi{3 if self.fmi3 else 2}DoStep"), self.component

    def stepper(self):
        """A function (t, h) doing one doStep from t over h, through a prepared call (typed.prepared); kept, as
        a reader is."""
        if "step" not in self.accessors:
            self.accessors["step"] = self._stepper()
        return self.accessors["step"]

    def _stepper(self):
        from ctypes import byref, c_bool, c_double, c_void_p
        component = c_void_p(self.component)
        do_step = typed.prepared(self._slave, f"fmi{3 if self.fmi3 else 2}DoStep", self.python)
        if not self.fmi3:
            def step2(t, h):
                status = do_step(component, c_double(t), c_double(h), 1)
                if status > typed.WARNING:
                    self.stepped(status, t, h)
            return step2
        event, terminate, early, last = c_bool(), c_bool(), c_bool(), c_double()
        flags = (byref(event), byref(terminate), byref(early), byref(last))

        def step(t, h):
            status = do_step(component, c_double(t), c_double(h), True, *flags)
            if status > typed.WARNING or terminate.value or early.value:
                self.stepped(status, t, h, terminate.value, early.value, last.value)
        return step

    def stepped(self, status, t, h, terminate=False, early=False, last=0.0):
        """Raise what a doStep(t, h) that did not simply succeed means: CosimError for a status worse than
        warning, Terminated for an FMU that asks to end the simulation (FMI 2.0: fmi2Discard, then
        fmi2Terminated; 3.0: terminateSimulation), CosimError for an FMI 3.0 early return (_returned3)."""
        if status > typed.WARNING:
            if status == DISCARD and not self.fmi3:
                self._terminated2(t, h)   # raises Terminated if the FMU asks to end the simulation
            self.failure("doStep")(status, t)
        self._returned3(t, h, terminate, early, last)

    def failure(self, name):
        """failed(status, t=None) for a prepared call `name` of the stepping loop: raises failed_call's error
        with the FMU's whole log: an error ends the run, so no error line of an earlier call is there to be
        taken."""
        def failed(status, t=None):
            raise self.failed_call(name, status, t)
        return failed

    def failed_call(self, name, status, t=None, since=0):
        """The CosimError of the call `name` that returned `status` (at time t, if given), naming the FMU, the
        call, the time and the FMU's own account of it (its latest error line logged since index `since`, else
        its latest line); after Error or Fatal the instance is marked failed."""
        self._failed = status >= ERROR
        when = f" at t = {t:.6g} s" if t is not None else ""
        label = STATUS[status].lower() if 0 <= status < len(STATUS) else f"status {status}"
        return CosimError(f"{self.instance}: {name} returned {label}{when}{self._last_log(since)}")

    def _terminated2(self, t, h):
        """After fmi2Discard from doStep(t, h): raise Terminated if the FMU asks to end the simulation (FMI 2.0,
        4.2.3: fmi2GetBooleanStatus(fmi2Terminated)), at its fmi2LastSuccessfulTime (t + h if it gives none)."""
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated
        try:
            if not self._slave.getBooleanStatus(fmi2Terminated):
                return
        except FMICallException:   # an FMU that cannot say: an ordinary discard
            return
        try:
            when = self._slave.getRealStatus(fmi2LastSuccessfulTime)
        except FMICallException:
            when = t + h
        raise Terminated(self.instance, min(max(when, t), t + h))

    def _returned3(self, t, h, terminate, early, last):
        """fmi3DoStep(t, h) returned terminateSimulation or earlyReturn: the run ends at t + h, as fmpy and
        fmusim end it; an early return, which the master does not allow at instantiation (earlyReturnAllowed
        false: its grid is fixed), is an error (FMI 3.0, fmi3DoStep), as it is in both."""
        if early:
            raise CosimError(f"{self.instance}: doStep returned early at t = {last:.6g} s (step from t = {t:.6g} s), "
                             f"which this master does not allow (earlyReturnAllowed false){self._last_log()}")
        raise Terminated(self.instance, t + h)
