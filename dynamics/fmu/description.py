"""The FMU's ``modelDescription.xml`` (FMI 2.0) from its variable table."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from ..simulate import DT
from .variables import VariableTable

__all__ = ["model_description", "SOURCE_FILES", "STOP_TIME_S"]

#: C files of the FMU's sources/ that a tool compiles (the headers beside them).
SOURCE_FILES = ("model.c", "fmi2_wrapper.c")
#: DefaultExperiment stop time (s): long enough for the sweep protocol's cycles to settle.
STOP_TIME_S = 50.0


def _g(v: float) -> str:
    return repr(float(v))


def model_description(
    identifier: str,
    title: str,
    description: str,
    guid: str,
    tool: str,
    table: VariableTable,
    kind: str,
) -> bytes:
    """The XML document (UTF-8 bytes) of an FMU of ``kind`` "cs" or "me"."""
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": title,
            "guid": guid,
            "description": description,
            "generationTool": tool,
            "variableNamingConvention": "flat",
            "numberOfEventIndicators": "0",
        },
    )
    common = {
        "modelIdentifier": identifier,
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    }
    if kind == "cs":
        iface = ET.SubElement(
            root,
            "CoSimulation",
            {**common, "canHandleVariableCommunicationStepSize": "true"},
        )
    else:
        iface = ET.SubElement(
            root, "ModelExchange", {**common, "completedIntegratorStepNotNeeded": "false"}
        )
    files = ET.SubElement(iface, "SourceFiles")
    for name in SOURCE_FILES:
        ET.SubElement(files, "File", {"name": name})
    units = ET.SubElement(root, "UnitDefinitions")
    for u in sorted({v.unit for v in table.variables if v.unit not in ("-", "")}):
        ET.SubElement(units, "Unit", {"name": u})
    cats = ET.SubElement(root, "LogCategories")
    ET.SubElement(cats, "Category", {"name": "logStatusError", "description": "errors"})
    ET.SubElement(
        root,
        "DefaultExperiment",
        {"startTime": "0.0", "stopTime": _g(STOP_TIME_S), "stepSize": _g(DT), "tolerance": "1e-06"},
    )
    mv = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(table.variables):
        attrs = {
            "name": v.name,
            "valueReference": str(vr),
            "description": v.description,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.causality in ("output", "local"):
            attrs["initial"] = "calculated"
        sv = ET.SubElement(mv, "ScalarVariable", attrs)
        real: dict[str, str] = {}
        if v.unit not in ("-", ""):
            real["unit"] = v.unit
        if v.lo is not None:
            real["min"] = _g(v.lo)
        if v.hi is not None:
            real["max"] = _g(v.hi)
        if v.start is not None:
            real["start"] = _g(v.start)
        if v.derivative_of is not None:
            real["derivative"] = str(v.derivative_of + 1)
        ET.SubElement(sv, "Real", real)
    ms = ET.SubElement(root, "ModelStructure")
    index = {id(v): i + 1 for i, v in enumerate(table.variables)}
    outputs = [v for v in table.variables if v.causality == "output"]
    ders = [v for v in table.variables if v.derivative_of is not None]
    el = ET.SubElement(ms, "Outputs")
    for v in outputs:
        ET.SubElement(el, "Unknown", {"index": str(index[id(v)])})
    if ders:
        el = ET.SubElement(ms, "Derivatives")
        for v in ders:
            ET.SubElement(el, "Unknown", {"index": str(index[id(v)])})
    initial = [v for v in table.variables if v.causality in ("output", "local")]
    el = ET.SubElement(ms, "InitialUnknowns")
    for v in initial:
        ET.SubElement(el, "Unknown", {"index": str(index[id(v)])})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
