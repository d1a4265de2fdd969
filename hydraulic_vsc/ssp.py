"""SSP 1.0 archives (System Structure and Parameterization): export a scenario, and read one back.

An exported archive holds SystemStructure.ssd and the FMUs under resources/. Components are named after the
scenario's instances (plant, controller); connectors, connections (with ssc:LinearTransformation for scaled
ones), parameter values (inline ssv:ParameterSet) and the start and stop time are standard SSP, which
libcosim and fmpy read. SSP 1.0 has no signal sources, and libcosim takes no connection from a system
connector, so each signal becomes a component of its own: a SignalSource FMU named source_INSTANCE_INPUT whose
output y drives the input (constant, step, ramp or sine; a table cannot be exported). Its y at t_k is the
signal at t_k, so every master sees the inputs our master's signals give. The exchange step, coupling and
name maps travel in an annotation of type ANNOTATION, which `hydraulic-vsc run system.ssp` reads and
other masters ignore. SSD names are the FMUs' own variable names. The project's FMUs are written as copies whose
defaults are the parameter values (DEFAULTS), for masters that do not apply the bindings (fmpy's simulate_ssp).
"""
import json
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .files import atomic_open
from .master import FMU, CosimError, parse_value
from .master.cosim import parse_connection, split, unit_of
from .master.typed import family
from .master.unzip import unzip_to_temp
from .scenario import Scenario
from .hvsc_spec.signals import CODES

NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
ANNOTATION = "org.hydraulic-vsc.scenario"
HVSC = "urn:hydraulic-vsc:scenario"
for _prefix, _uri in {**NS, "hvsc": HVSC}.items():
    ET.register_namespace(_prefix, _uri)


def _q(tag):
    prefix, name = tag.split(":")
    return f"{{{NS.get(prefix, HVSC)}}}{name}"


def source_name(dest):
    """The SignalSource component that drives input 'instance.name'. It must not start with an instance's
    name: fmpy's SSP runner gives a component every parameter whose name starts with the component's."""
    return "source_" + dest.replace(".", "_")


def source_parameters(spec, dest):
    """{parameter: value} of a SignalSource FMU for a scenario signal spec."""
    codes = {kind: code for code, kind in CODES.items()}
    if not isinstance(spec, dict) or spec.get("type") not in codes:
        raise CosimError(f"signal {dest}: a {spec.get('type') if isinstance(spec, dict) else spec!r} signal "
                         f"cannot be exported to SSP (constant, step, ramp and sine can)")
    return {"type": codes[spec["type"]], **{k: v for k, v in spec.items() if k != "type"}}


def _typed(parent, var, value=None):
    """<ssc:Real unit=.../> (or ssv:Real value=... with `value`) for a model variable."""
    kind = {"Enumeration": "Integer"}.get(family(var), family(var) or "String")   # an Enumeration's value is its number
    prefix = "ssv" if value is not None else "ssc"
    el = ET.SubElement(parent, _q(f"{prefix}:{kind}"))
    if value is not None:
        el.set("value", str(value).lower() if isinstance(value, bool) else value if isinstance(value, str)
               else repr(value))
    if kind == "Real" and unit_of(var):
        el.set("unit", unit_of(var))
    return el


def export(scenario, fmus, source, out, parameters=None):
    """Write scenario (with its FMUs {instance: path}, and `source` the SignalSource FMU) as an SSP 1.0
    archive at `out`; return the path."""
    if scenario.events:
        raise CosimError("a scenario with events cannot be exported: SSP 1.0 has no way to change a parameter "
                         "during a run")
    if scenario.inputs:
        raise CosimError("a scenario with input tables cannot be exported: SSP 1.0 has no input signals "
                         "(export its signals of type constant, step, ramp or sine instead)")
    fmus, parameters, connections = _with_sources(scenario, fmus, source, {**scenario.parameters,
                                                                           **(parameters or {})})
    names = scenario.names
    loaded = {inst: FMU(path, inst, names=names.get(inst)) for inst, path in fmus.items()}
    own = {inst: {system: var.name for system, var in fmu.variables.items()} for inst, fmu in loaded.items()}

    root = ET.Element(_q("ssd:SystemStructureDescription"), {"version": "1.0", "name": "hydraulic-vsc",
                                                             "generationTool": "hydraulic-vsc"})
    system = ET.SubElement(root, _q("ssd:System"), {"name": "system", "description": scenario.description})
    elements = ET.SubElement(system, _q("ssd:Elements"))
    by_file = {}   # one archive member per FMU file and defaults, shared by its instances
    for inst, fmu in loaded.items():
        typed = _typed_parameters(inst, fmu, {split(k)[1]: v for k, v in parameters.items() if split(k)[0] == inst})
        defaults = typed if typed and _reads_defaults(fmus[inst]) else {}
        key = (str(Path(fmus[inst]).resolve()), json.dumps(defaults, sort_keys=True))
        if key not in by_file:
            name = f"resources/{Path(fmus[inst]).name}"
            by_file[key] = name if name not in by_file.values() else f"resources/{inst}_{Path(fmus[inst]).name}"
        _component(elements, inst, fmu, by_file[key], typed)
    _connections(ET.SubElement(system, _q("ssd:Connections")), connections, own)
    annotations = ET.SubElement(system, _q("ssd:Annotations"))
    note = ET.SubElement(ET.SubElement(annotations, _q("ssc:Annotation"), {"type": ANNOTATION}), _q("hvsc:Scenario"))
    note.text = json.dumps({"step": scenario.step, "coupling": scenario.coupling, "names": names})
    ET.SubElement(root, _q("ssd:DefaultExperiment"), {"startTime": repr(float(scenario.start_time)),
                                                      "stopTime": repr(float(scenario.stop_time))})
    with atomic_open(out, "wb") as f:
        with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("SystemStructure.ssd", ET.tostring(root, xml_declaration=True, encoding="UTF-8"))
            for (file, defaults), member in by_file.items():
                if defaults:
                    z.writestr(member, _with_defaults(file, json.loads(defaults)))
                else:
                    z.write(file, member)
    return Path(out)


DEFAULTS = "resources/hvsc_defaults.json"   # read by fmu_src/declared.py at instantiation


def _reads_defaults(path):
    """Whether the FMU is one of the project's, whose instances take their defaults from DEFAULTS."""
    with zipfile.ZipFile(path) as z:
        return any(n.startswith("resources/hvsc_") and n.endswith("/fmu_src/declared.py") for n in z.namelist())


def _with_defaults(path, defaults):
    """The bytes of a copy of the project FMU at `path` whose parameter defaults are `defaults` {name: value}:
    its instances start with them (DEFAULTS) and its model description's start values say so. A master that
    does not apply the archive's parameter values (fmpy's simulate_ssp without a parameter_set) then runs the
    exported system all the same."""
    import io
    out = io.BytesIO()
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                for sv in root.iter("ScalarVariable"):
                    if sv.get("name") in defaults:
                        value = defaults[sv.get("name")]
                        sv[0].set("start", str(value).lower() if isinstance(value, bool) else str(value))
                data = ET.tostring(root, xml_declaration=True, encoding="UTF-8")
            dst.writestr(item, data)
        dst.writestr(DEFAULTS, json.dumps(defaults))
    return out.getvalue()


def _with_sources(scenario, fmus, source, parameters):
    """(fmus, parameters, connections) with a SignalSource component for each of the scenario's signals,
    its parameters and its connection into the signal's input."""
    fmus, parameters, connections = dict(fmus), dict(parameters), list(scenario.connections)
    for dest, spec in scenario.signals.items():
        component = source_name(dest)
        if component in fmus:
            raise CosimError(f"cannot export the signal into {dest}: an instance is already named {component}")
        fmus[component] = source
        parameters.update({f"{component}.{k}": v for k, v in source_parameters(spec, dest).items()})
        connections.append([f"{component}.y", dest])
    return fmus, parameters, connections


def _typed_parameters(inst, fmu, mine):
    """{FMU variable name: value} of the parameter values `mine` {system name: value}, typed and checked by the
    FMU's model description."""
    typed = {}
    for name, value in mine.items():
        var = fmu.variable(name, ("parameter", "input"))
        try:
            typed[var.name] = parse_value(value, var, fmu.strict.get(name))
        except ValueError as e:
            raise CosimError(f"{inst}.{e}") from None
    return typed


def _component(elements, inst, fmu, member, typed):
    """The ssd:Component of one instance: its connectors, and its parameter values `typed` {FMU name: value}."""
    comp = ET.SubElement(elements, _q("ssd:Component"), {"name": inst, "source": member,
                                                         "type": "application/x-fmu-sharedlibrary"})
    connectors = ET.SubElement(comp, _q("ssd:Connectors"))
    for causality in ("input", "output", "parameter"):
        for name in fmu.names(causality):
            var = fmu.variables[name]
            _typed(ET.SubElement(connectors, _q("ssd:Connector"), {"name": var.name, "kind": causality}), var)
    if not typed:
        return
    values = ET.SubElement(ET.SubElement(ET.SubElement(comp, _q("ssd:ParameterBindings")),
                                         _q("ssd:ParameterBinding")), _q("ssd:ParameterValues"))
    pset = ET.SubElement(values, _q("ssv:ParameterSet"), {"version": "1.0", "name": "parameters"})
    plist = ET.SubElement(pset, _q("ssv:Parameters"))
    by_name = {v.name: v for v in fmu.md.modelVariables}
    for name, value in typed.items():
        _typed(ET.SubElement(plist, _q("ssv:Parameter"), {"name": name}), by_name[name], value)


def _connections(parent, connections, own):
    """ssd:Connection elements under `parent`, by the FMUs' own variable names (own: {instance: {system
    name: FMU name}}), with ssc:LinearTransformation where scaled."""
    for connection in connections:
        start, dest, scaling = parse_connection(connection)
        (a, y), (b, x) = split(start), split(dest)
        con = ET.SubElement(parent, _q("ssd:Connection"), {
            "startElement": a, "startConnector": own[a][y], "endElement": b, "endConnector": own[b][x]})
        if scaling:
            ET.SubElement(con, _q("ssc:LinearTransformation"), {"factor": repr(scaling[0]),
                                                                "offset": repr(scaling[1])})


def load(path):
    """A Scenario from an SSP archive (SystemStructure.ssd and resources/)."""
    if not Path(path).is_file():   # a device or a FIFO would be read for ever
        raise CosimError(f"SSP archive not found or not a file: {path}")
    try:
        return _load(path)
    except (ValueError, TypeError, AttributeError, KeyError, zipfile.BadZipFile, OSError) as e:
        raise CosimError(f"{path} is not a valid SSP archive ({' '.join(str(e).split())})") from None


def _load(path):
    folder = unzip_to_temp(path, "hvsc_ssp_", "SSP archive")
    try:
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
    except (OSError, ET.ParseError) as e:
        raise CosimError(f"{path}: no readable SystemStructure.ssd ({e})") from None
    system = root.find("ssd:System", NS)
    if system is None:
        raise CosimError(f"{path}: SystemStructure.ssd has no ssd:System")
    note = system.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/hvsc:Scenario", {**NS, "hvsc": HVSC})
    extra = json.loads(note.text) if note is not None and note.text else {}
    if not isinstance(extra, dict):
        raise ValueError(f"its {ANNOTATION} annotation is not a JSON object")
    names = extra.get("names", {})
    system_name = {inst: {fmu: mine for mine, fmu in m.items()} for inst, m in names.items()}
    fmus, parameters = {}, {}
    for comp in system.findall("ssd:Elements/ssd:Component", NS):
        inst, source = comp.get("name"), comp.get("source", "")
        target = (folder / source).resolve()
        if not source or ":" in source or folder.resolve() not in target.parents:   # ':': a URI scheme or a drive
            raise CosimError(f"{path}: component {inst} has source {source!r} outside the archive")
        fmus[inst] = str(target)
        for p in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                              "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            typed = next(iter(p), None)
            if typed is not None and typed.get("value") is not None:
                value = typed.get("value")
                name = system_name.get(inst, {}).get(p.get("name"), p.get("name"))
                parameters[f"{inst}.{name}"] = value
    connections = []
    for c in system.findall("ssd:Connections/ssd:Connection", NS):
        if c.get("startElement") is None or c.get("endElement") is None:
            raise CosimError(f"{path}: connections to the system's own connectors are not supported "
                             f"({c.get('startConnector')} -> {c.get('endConnector')})")
        ends = [f"{c.get(e)}.{system_name.get(c.get(e), {}).get(c.get(k), c.get(k))}"
                for e, k in (("startElement", "startConnector"), ("endElement", "endConnector"))]
        t = c.find("ssc:LinearTransformation", NS)
        connections.append(ends if t is None else {"from": ends[0], "to": ends[1],
                                                   "factor": float(t.get("factor", 1.0)),
                                                   "offset": float(t.get("offset", 0.0))})
    experiment = root.find("ssd:DefaultExperiment", NS)
    times = {k: float(experiment.get(k)) for k in ("startTime", "stopTime")
             if experiment is not None and experiment.get(k) is not None}
    return Scenario(fmus=fmus, connections=connections, parameters=parameters,
                    step=extra.get("step", 0.003), start_time=times.get("startTime", 0.0),
                    stop_time=times.get("stopTime", 10.0), coupling=extra.get("coupling", "gauss-seidel"),
                    names=names, description=system.get("description", ""), folder=folder)
