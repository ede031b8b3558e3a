"""``modelDescription.xml`` (FMI 3.0 and 2.0 Co-Simulation) and the FMI 3 ``sources/buildDescription.xml`` of an
exported FMU, valid against the standard's schemas (checked with fmpy's validation in tests/test_fmu.py)."""

from __future__ import annotations

import datetime as _dt
import xml.etree.ElementTree as ET
from typing import List, Optional

from .._version import __version__
from .variables import OUT_DATA, OUT_LAST, OUT_NOW, UNITS, Var, depends_on_inputs

LOG_CATEGORIES = [("logEvents", "initialization and other events (with debug logging on)"),
                  ("logStatusWarning", "warnings"), ("logStatusError", "errors: always logged")]


def _num(x: float) -> str:
    return repr(float(x))


def _xml(root: ET.Element) -> bytes:
    ET.indent(root, space="  ")
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"


def _units(parent: ET.Element, variables: List[Var]) -> None:
    used = sorted({v.unit for v in variables if v.unit})
    if not used:
        return
    ud = ET.SubElement(parent, "UnitDefinitions")
    for u in used:
        e = ET.SubElement(ud, "Unit", name=u)
        ET.SubElement(e, "BaseUnit", {k: str(x) for k, x in UNITS[u].items()})


def _common(name: str, description: str, token_attr: str, token: str, fmi: str) -> ET.Element:
    return ET.Element("fmiModelDescription", {
        "fmiVersion": fmi, "modelName": name, token_attr: token, "description": description,
        "generationTool": f"flexjoint {__version__}",
        "generationDateAndTime": _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
        .replace("+00:00", "Z"),
        "variableNamingConvention": "flat",
    })


def model_description_3(model_identifier: str, name: str, description: str, token: str, variables: List[Var],
                        T_s: float, stop_time: float, step: float, mode: str) -> bytes:
    root = _common(name, description, "instantiationToken", token, "3.0")
    ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "canHandleVariableCommunicationStepSize": "true",
        "fixedInternalStepSize": _num(T_s), "canGetAndSetFMUState": "false", "canSerializeFMUState": "false",
        "providesIntermediateUpdate": "false", "hasEventMode": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
    })
    _units(root, variables)
    lc = ET.SubElement(root, "LogCategories")
    for c, d in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", name=c, description=d)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=_num(stop_time), stepSize=_num(step))
    mv = ET.SubElement(root, "ModelVariables")
    for v in variables:
        a = {"name": v.name, "valueReference": str(v.vr), "causality": v.causality}
        if v.description:
            a["description"] = v.description
        if v.causality == "independent":
            a["variability"] = "continuous"
        elif v.causality == "parameter":
            a.update(variability="tunable", start=_num(v.start))
        elif v.causality == "input":
            a.update(variability="continuous", start=_num(v.start))
        else:
            a["variability"] = "continuous"
        if v.unit:
            a["unit"] = v.unit
        ET.SubElement(mv, "Float64", a)
    ms = ET.SubElement(root, "ModelStructure")
    inputs = {(v.joint, v.name.rsplit("_", 1)[0]): v for v in variables if v.causality == "input"}
    for v in variables:
        if v.causality == "output":
            ET.SubElement(ms, "Output", _deps3(v, mode, inputs))
    for v in variables:
        if v.causality == "output":
            ET.SubElement(ms, "InitialUnknown", valueReference=str(v.vr))
    return _xml(root)


def _link_inputs(v: Var, inputs: dict) -> List[Var]:
    return [inputs[(v.joint, k)] for k in ("q", "q_dot", "q_ddot") if (v.joint, k) in inputs]


def _deps3(v: Var, mode: str, inputs: dict) -> dict:
    a = {"valueReference": str(v.vr)}
    if v.kind in (OUT_NOW, OUT_LAST, OUT_DATA):
        dep = _link_inputs(v, inputs) if depends_on_inputs(v, mode) else []
        a["dependencies"] = " ".join(str(x.vr) for x in dep)
    return a


def model_description_2(model_identifier: str, name: str, description: str, token: str, variables: List[Var],
                        T_s: float, stop_time: float, step: float, mode: str,
                        source_files: Optional[List[str]]) -> bytes:
    root = _common(name, description, "guid", token, "2.0")
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": model_identifier, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false", "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false",
    })
    if source_files:
        sf = ET.SubElement(cs, "SourceFiles")
        for f in source_files:
            ET.SubElement(sf, "File", name=f)
    _units(root, variables)
    lc = ET.SubElement(root, "LogCategories")
    for c, d in LOG_CATEGORIES:
        ET.SubElement(lc, "Category", name=c, description=d)
    ET.SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=_num(stop_time), stepSize=_num(step))
    mv = ET.SubElement(root, "ModelVariables")
    index = {}
    for i, v in enumerate(variables, 1):
        index[v.vr] = i
        a = {"name": v.name, "valueReference": str(v.vr), "causality": v.causality}
        if v.description:
            a["description"] = v.description
        r = {}
        if v.causality == "parameter":
            a.update(variability="tunable", initial="exact")
            r["start"] = _num(v.start)
        elif v.causality == "input":
            a["variability"] = "continuous"
            r["start"] = _num(v.start)
        else:
            a.update(variability="continuous", initial="calculated")
        sv = ET.SubElement(mv, "ScalarVariable", a)
        if v.unit:
            r["unit"] = v.unit
        ET.SubElement(sv, "Real", r)
    ms = ET.SubElement(root, "ModelStructure")
    inputs = {(v.joint, v.name.rsplit("_", 1)[0]): v for v in variables if v.causality == "input"}
    outs = ET.SubElement(ms, "Outputs")
    for v in variables:
        if v.causality == "output":
            dep = _link_inputs(v, inputs) if depends_on_inputs(v, mode) else []
            ET.SubElement(outs, "Unknown", index=str(index[v.vr]), dependencies=" ".join(str(index[x.vr]) for x in dep))
    iu = ET.SubElement(ms, "InitialUnknowns")
    for v in variables:
        if v.causality == "output":
            ET.SubElement(iu, "Unknown", index=str(index[v.vr]))
    return _xml(root)


def build_description_3(model_identifier: str, source_files: List[str]) -> bytes:
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    bc = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    sfs = ET.SubElement(bc, "SourceFileSet", language="C99")
    for f in source_files:
        ET.SubElement(sfs, "SourceFile", name=f)
    ET.SubElement(bc, "Library", name="m", description="the C math library (libm)")
    return _xml(root)
