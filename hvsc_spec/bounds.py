"""The exclusive bounds of the parameter tables, declared in a model description as an annotation of the tool.

FMI's min and max are inclusive: a parameter that must be strictly above its min (`positive` in a table, e.g.
beta > 0) declares no min, and its bound travels in the model description's annotation of the tool
`hydraulic-vsc`, which a master may read to refuse a value before any run (the project's master does):

    <Tool name="hydraulic-vsc"><Bounds><Bound variable="beta" greaterThan="0.0"/>...</Bounds></Tool>

in FMI 2.0's VendorAnnotations; FMI 3.0 puts the same Bounds in <Annotations><Annotation type="hydraulic-vsc">.
Both editions' XML writers call `annotate`.
"""
from dataclasses import fields

TOOL = "hydraulic-vsc"


def strict_bounds(*tables):
    """{name: lower bound} of every field of the tables that must be strictly above its min."""
    return {f.name: float(f.metadata["min"]) for table in tables for f in fields(table)
            if f.metadata.get("positive") and f.metadata.get("min") is not None}


def annotate(root, bounds):
    """Add the tool's annotation of `bounds` ({variable: lower bound, exclusive}) to the fmiModelDescription
    element `root` (FMI 2.0 or 3.0, by its fmiVersion), where each version's schema puts annotations."""
    if not bounds:
        return root
    content = root.makeelement("Bounds", {})
    for name, lower in bounds.items():
        content.append(content.makeelement("Bound", {"variable": name, "greaterThan": repr(float(lower))}))
    if root.get("fmiVersion", "").startswith("3"):
        holder = root.find("Annotations")
        if holder is None:
            holder = root.makeelement("Annotations", {})
            root.append(holder)   # the last element of an FMI 3.0 model description
        tool = holder.makeelement("Annotation", {"type": TOOL})
    else:
        holder = root.find("VendorAnnotations")
        if holder is None:
            holder = root.makeelement("VendorAnnotations", {})
            root.insert(list(root).index(root.find("ModelVariables")), holder)   # FMI 2.0: just before them
        tool = holder.makeelement("Tool", {"name": TOOL})
    tool.append(content)
    holder.append(tool)
    return root


def read(root):
    """{variable: lower bound, exclusive} from the tool's annotation in a parsed model description (either
    version); {} when it has none (another tool's FMU)."""
    tools = root.findall("VendorAnnotations/Tool[@name='%s']" % TOOL) + \
        root.findall("Annotations/Annotation[@type='%s']" % TOOL)
    return {b.get("variable"): float(b.get("greaterThan")) for tool in tools for b in tool.iterfind("Bounds/Bound")}
