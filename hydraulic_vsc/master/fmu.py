"""One FMI 2.0 or 3.0 co-simulation FMU loaded with fmpy: its interface, typed access, log and failure handling
(the stepping loop's prepared calls: master.calls)."""
import zipfile
from pathlib import Path

from . import pythonfmu_hygiene as imports, typed
from ..hvsc_spec import bounds
from .calls import STATUS, PreparedCalls
from .errors import CosimError, did_you_mean
from .logger import INSTANCES, callbacks
from .unzip import check_archive, unzip_to_temp


def _strict_bounds(path):
    """{FMU variable name: exclusive lower bound} from the model description's annotation of the tool
    hydraulic-vsc (hvsc_spec.bounds); {} for an FMU without it, another tool's."""
    with zipfile.ZipFile(path) as archive:
        xml = archive.read("modelDescription.xml")
    if bounds.TOOL.encode() not in xml:
        return {}
    import xml.etree.ElementTree as ET
    return bounds.read(ET.fromstring(xml))


_EXTRACTED = {}   # (path, size, mtime, guid) -> the folder an FMU was unzipped to in this process


def _extracted(path, md):
    """The folder `path` is unzipped to, once per process and version of the file: runs of a sweep in one
    worker then instantiate afresh without unzipping again (an FMU that may be instantiated only once per
    process gets a folder of its own each time). The folders go when the process exits."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_size, stat.st_mtime_ns, md.guid)   # a rebuild may keep size and time
    once = getattr(md.coSimulation, "canBeInstantiatedOnlyOncePerProcess", False)
    if key not in _EXTRACTED or once:
        folder = str(unzip_to_temp(path, f"hvsc_{path.stem}_", "FMU"))
        if once:
            return folder
        _EXTRACTED[key] = folder
    return _EXTRACTED[key]


class FMU(PreparedCalls):
    """A loaded, not yet instantiated FMU. `path` is the .fmu file; `instance` the instance name.

    `names` maps the names the system uses to the FMU's own ({"F": "force"}): everything outside this
    class sees only the system's names, so an FMU from another tool takes a slot without renaming.
    """
    in_process = True   # its FMI functions are this process's to call (master.native)

    def __init__(self, path, instance, verbose=False, names=None):
        from fmpy import read_model_description  # fmpy is imported only when an FMU is opened

        self.path, self.instance, self.verbose = Path(path), instance, verbose
        try:
            check_archive(self.path, "FMU")
        except CosimError as e:
            raise CosimError(f"{instance}: {e}") from None
        try:
            self.md = read_model_description(str(self.path), validate=False)
        except (zipfile.BadZipFile, OSError, KeyError) as e:
            raise CosimError(f"{instance}: {self.path} is not a readable FMU ({e})") from None
        except Exception as e:  # fmpy raises plain Exceptions for malformed model descriptions
            raise CosimError(f"{instance}: {self.path} has an invalid modelDescription.xml ({e})") from None
        if self.md.fmiVersion not in ("2.0", "3.0") or self.md.coSimulation is None:
            raise CosimError(f"{instance}: {self.path} is not an FMI 2.0 or 3.0 co-simulation FMU "
                             f"(fmiVersion {self.md.fmiVersion})")
        self.fmi3 = self.md.fmiVersion == "3.0"
        # pythonfmu's binaries take the GIL at every call: the master calls them holding it (typed.prepared)
        self.python = (self.md.generationTool or "").lower().startswith("pythonfmu")
        if self.fmi3:   # the master speaks FMI 2.0's names for Float64 and Int32 (typed.FAMILY for the others)
            for v in self.md.modelVariables:
                v.type = typed.FMI3_AS_FMI2.get(v.type, v.type)
        own = {v.name for v in self.md.modelVariables}
        names = dict(names or {})
        if len(set(names.values())) < len(names):
            raise CosimError(f"{instance}: the name map gives two names to one variable ({names})")
        for system_name, fmu_name in names.items():
            if fmu_name not in own:
                raise CosimError(f"{instance} ({self.path.name}) has no variable '{fmu_name}' "
                                 f"(name map {system_name} -> {fmu_name}){did_you_mean(fmu_name, own)}")
            if system_name in own and system_name not in names.values():
                raise CosimError(f"{instance}: name map {system_name} -> {fmu_name} hides the FMU's own "
                                 f"'{system_name}'")
        system = {fmu_name: system_name for system_name, fmu_name in names.items()}
        self._system_name = lambda name: system.get(name, name)
        self.variables = {self._system_name(v.name): v for v in self.md.modelVariables}
        # an FMI 3.0 array of numbers is also its elements, y[1], y[2], ... (typed.Element)
        self.elements = {name: typed.elements(v, name) for name, v in self.variables.items()
                         if typed.family(v) == "Array" and typed.FAMILY.get(v.type) in typed.NUMERIC}
        self.variables.update({e.name: e for parts in self.elements.values() for e in parts})
        # each array's values as last set (FMI 3.0 sets an array whole), from its start values (0 without)
        self._held = {self.variables[name].valueReference: [typed.number(e.start, e) for e in parts]
                      for name, parts in self.elements.items()}
        self.strict = {self._system_name(n): lower for n, lower in _strict_bounds(self.path).items()}
        self.base_units = {u.name: u.baseUnit for u in self.md.unitDefinitions if u.baseUnit is not None}
        experiment = self.md.defaultExperiment
        self.default_tolerance = float(experiment.tolerance) if experiment and experiment.tolerance else None
        self.declared_feedthrough = None   # None: as ModelStructure says; False: no output on an input; True: all
        self._named, self._feeds = {}, {}   # names() by causality, feedthrough() by declared_feedthrough
        self.accessors = {}   # its readers, writers, stepper and set calls, kept while it lives (PreparedCalls)
        self.log = []          # (status label, message) in the order the FMU sent them
        self._slave = None
        self.reuse = False    # free() keeps the instance, terminated, and the next instantiate() resets it
        self._parked = False  # the instance is kept, terminated, for reset
        self._failed = False  # after Error or Fatal, FMI allows only freeInstance
        self._unzipped = None
        self._imports = None   # what pythonfmu_hygiene.left returned, until free

    def variable(self, name, causality=None):
        """The model variable `name`, checked to exist (and to have one of the given causalities)."""
        var = self.variables.get(name)
        if var is None:
            raise CosimError(f"{self.instance} ({self.path.name}) has no variable '{name}'"
                             f"{did_you_mean(name, self.variables, f'{self.instance}.')}")
        if causality and var.causality not in causality:
            raise CosimError(f"{self.instance}.{name} is {var.causality}, expected {' or '.join(causality)}")
        return var

    def names(self, causality):
        """The system's names of the variables of a causality, an array of numbers as its elements (a new list;
        made once per causality: every run asks)."""
        if causality not in self._named:
            self._named[causality] = [x for v in self.md.modelVariables if v.causality == causality
                                      for x in self._expand(self._system_name(v.name))]
        return list(self._named[causality])

    def _expand(self, name):
        """[name], or an array's element names."""
        return [e.name for e in self.elements[name]] if name in self.elements else [name]

    def feedthrough(self):
        """{output name: set of input names it depends on directly}, from ModelStructure, or as the user
        stated (declared_feedthrough False: none; True: every output on every input); made once per statement,
        to be read, not changed.

        An output without a dependencies attribute depends on every input (FMI 2.0, 5.2.8).
        """
        if self.declared_feedthrough not in self._feeds:
            self._feeds[self.declared_feedthrough] = self._dependencies()
        return self._feeds[self.declared_feedthrough]

    def _dependencies(self):
        inputs = set(self.names("input"))
        if self.declared_feedthrough is not None:
            return {name: set(inputs) if self.declared_feedthrough else set() for name in self.names("output")}
        deps = {}
        for unknown in self.md.outputs:
            d = unknown.dependencies
            on = inputs if d is None else {x for v in d for x in self._expand(self._system_name(v.name))} & inputs
            for name in self._expand(self._system_name(unknown.variable.name)):
                deps[name] = on
        for name in self.names("output"):
            deps.setdefault(name, inputs)
        return deps

    def silent_outputs(self):
        """The outputs whose ModelStructure gives no dependencies attribute (FMI 2.0: they depend on every
        input)."""
        listed = {x for u in self.md.outputs if u.dependencies is not None
                  for x in self._expand(self._system_name(u.variable.name))}
        return [name for name in self.names("output") if name not in listed]

    # --- life cycle -------------------------------------------------------------------------------
    def _receive(self, status, message):
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        self.log.append((label, message))
        if self.verbose:
            try:
                print(f"[{self.instance}] {label}: {message}", flush=True)
            except BrokenPipeError:   # the reader went away: the run goes on, the CLI ends quietly after it
                self.verbose = False

    def instantiate(self, start_time, stop_time, tolerance=None):
        """Instantiate and set up the experiment; tolerance: the relative tolerance for setupExperiment
        (FMI 3.0: enterInitializationMode), None for the model description's DefaultExperiment one."""
        self._start, self._stop = start_time, stop_time
        self._tolerance = tolerance if tolerance is not None else self.default_tolerance
        if self._parked:
            self._reset()
            return
        self._unzipped = _extracted(self.path, self.md)
        self.accessors.clear()   # a new instance: the old one's calls are no use
        INSTANCES[self.instance] = self
        kwargs = dict(guid=self.md.guid, unzipDirectory=self._unzipped,
                      modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.instance)
        token = imports.entering(self._unzipped)
        try:
            if self.fmi3:
                from fmpy.fmi3 import FMU3Slave
                self._slave = FMU3Slave(**kwargs)
                # FMI 3.0 takes a logger per instance, without varargs: no proxy, no dispatch by name
                self._slave.instantiate(loggingOn=True, logMessage=lambda env, status, category, message:
                                        self._receive(status, (message or b"").decode("utf-8", "replace")))
            else:
                from fmpy.fmi2 import FMU2Slave
                self._slave = FMU2Slave(**kwargs)
                self._slave.instantiate(callbacks=callbacks(), loggingOn=True)
        except Exception as e:
            self._slave = None
            raise CosimError(f"{self.instance}: cannot instantiate {self.path.name}: {e}{self._last_log()}") from None
        finally:
            self._imports = imports.left(token, self._slave is not None)
        if not self.fmi3:
            self.call("setupExperiment", tolerance=self._tolerance, startTime=start_time, stopTime=stop_time,
                      time=start_time)

    def _reset(self):
        """The kept instance back to the state instantiate leaves (fmi2Reset, fmi3Reset), set up for the run."""
        self._parked = False
        INSTANCES[self.instance] = self
        self.call("reset", time=self._start)
        if not self.fmi3:
            self.call("setupExperiment", tolerance=self._tolerance, startTime=self._start, stopTime=self._stop,
                      time=self._start)

    def enter_initialization(self):
        if self.fmi3:
            self.call("enterInitializationMode", tolerance=self._tolerance, startTime=self._start, stopTime=self._stop,
                      time=self._start)
        else:
            self.call("enterInitializationMode", time=self._start)

    def _last_log(self, since=0):
        """': message' of the FMU's own account of a failure logged since index `since`.

        An ERROR line is preferred: wrappers such as pythonfmu's follow the model's own message
        with a generic FATAL one.
        """
        recent = self.log[since:]
        for wanted in (("ERROR",), ("FATAL", "DISCARD", "WARNING"), None):
            for label, text in reversed(recent):
                if wanted is None or label in wanted:
                    return ": " + " ".join(text.split())
        return ""

    def call(self, function, *args, time=None, **kwargs):
        """Call an fmpy method; on a failed status raise CosimError naming the FMU, the call, the time (for doStep
        its first argument) and the FMU's log since the call (failed_call)."""
        since = len(self.log)
        try:
            return getattr(self._slave, function)(*args, **kwargs)
        except Exception as e:
            from fmpy.fmi1 import FMICallException   # fmpy's: only looked up when a call failed
            if not isinstance(e, FMICallException):
                raise
            raise self.failed_call(function, e.status, args[0] if function == "doStep" else time, since) from None

    def set(self, names, values, time=None):
        """Set variables by name; values must already have the variables' types (see typed.parse_value)."""
        groups, arrays = {}, {}
        for name, value in zip(names, values):
            var = self.variables[name]
            if isinstance(var, typed.Element) or name in self.elements:   # the whole array is set (held)
                whole = var.array if isinstance(var, typed.Element) else var
                held = arrays.setdefault(whole.valueReference, (whole, self._held[whole.valueReference]))[1]
                held[var.offset if isinstance(var, typed.Element) else slice(None)] = value
                continue
            vrs, vals = groups.setdefault(typed.call_type(var, self.fmi3), ([], []))
            vrs.append(var.valueReference)
            vals.append(value)
        for whole, held in arrays.values():
            vrs, vals = groups.setdefault(typed.call_type(whole, self.fmi3), ([], []))
            vrs.append(whole.valueReference)
            vals.extend(held)
        for kind, (vrs, vals) in groups.items():
            if kind == "String":   # fmpy's method encodes them
                self.call(f"set{kind}", vrs, vals, time=time)
            else:
                self.put(kind, vrs, vals, time)

    def free(self):
        """Terminate (unless the FMU failed) and free the instance; always safe to call. With `reuse` (and the
        FMU not failed), the terminated instance is kept for the next instantiate to reset."""
        if self._parked:
            if self.reuse:
                return
            self._parked = False
        elif self._slave is not None:
            try:
                if not self._failed:
                    self._slave.terminate()
                    if self.reuse:
                        self._parked = True
                        return
            except Exception:
                pass  # terminate after an error may fail too; freeing is what matters
        if self._slave is not None:
            try:
                self._slave.freeInstance()
            finally:
                self._slave = None
                self.accessors.clear()
        if INSTANCES.get(self.instance) is self:
            del INSTANCES[self.instance]
        imports.released(self._imports)
        self._imports = None
        self._unzipped = None   # the folder stays for the next instance of this FMU (see _extracted)

    def close(self):
        """Free the instance, a kept one too."""
        self.reuse = False
        self.free()
