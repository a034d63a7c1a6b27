"""``shimmy export fmu``: the model as an FMI 2.0 FMU for Simulink, Dymola, OpenModelica or
CarMaker (Co-Simulation by default, Model Exchange with ``--kind me``).

Example::

    shimmy export fmu --model dual_axle_9dof --set caster_deg=2 --out truck.fmu
    shimmy export fmu --calibration fit.json --kind me --out truck-me.fmu

``--calibration`` takes the JSON of ``shimmy calibrate --json``: its fitted values are applied
after ``--preset`` and before ``--set``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dynamics import ParameterError, ParamSet, get_model
from dynamics.registry import DEFAULT_MODEL

from .common import parse_overrides

__all__ = ["register", "cmd_export_fmu", "parameter_set", "read_calibration"]


def read_calibration(path: str, model_name: str) -> dict:
    """{"source": file name, "values": {edge name: fitted value}} from a calibration result
    (the JSON of ``shimmy calibrate --json``); raises ParameterError("calibration")."""
    try:
        data = json.loads(Path(path).read_text())
    except OSError as exc:
        raise ParameterError("calibration", f"cannot read {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ParameterError("calibration", f"{path} is not JSON: {exc}") from None
    params = data.get("parameters") if isinstance(data, dict) else None
    if not isinstance(params, dict) or not params:
        raise ParameterError("calibration", f"{path} has no fitted parameters")
    if data.get("model") and data["model"] != model_name:
        raise ParameterError(
            "calibration", f"{path} was fitted on model {data['model']}, not {model_name}"
        )
    values = {}
    for name, p in params.items():
        value = p.get("value") if isinstance(p, dict) else None
        if not isinstance(value, (int, float)):
            raise ParameterError("calibration", f"{path}: parameter {name} has no value")
        values[name] = float(value)
    return {"source": Path(path).name, "values": values}


def parameter_set(model, args: argparse.Namespace) -> tuple[ParamSet, dict | None]:
    """The exported parameter set: the preset, then a calibration's fitted values, then --set;
    and the calibration read (None without ``--calibration``)."""

    calibration = read_calibration(args.calibration, model.name) if args.calibration else None
    ps = model.param_set(preset=args.preset)
    if calibration:
        ps.update(calibration["values"])
    ps.update(parse_overrides(args.set))
    return ps, calibration


def cmd_export_fmu(args: argparse.Namespace) -> int:
    from dynamics.fmu import export_fmu

    model = get_model(args.model)
    overrides = parse_overrides(args.set)
    ps, calibration = parameter_set(model, args)
    info = export_fmu(
        model,
        ps,
        args.out,
        kind=args.kind,
        preset=args.preset,
        overrides=overrides,
        calibration=calibration,
    )
    what = {"cs": "Co-Simulation", "me": "Model Exchange"}[info.kind]
    if args.json:
        out = {
            "path": str(info.path),
            "kind": info.kind,
            "size_bytes": info.size_bytes,
            "guid": info.guid,
            "variables": info.variables,
            "seconds": info.seconds,
        }
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(
            f"{info.path}: FMI 2.0 {what} FMU of {model.name}, {info.variables} variables, "
            f"{info.size_bytes / 1024:.1f} KiB ({info.seconds:.1f} s)"
        )
    return 0


def register(sub, add_common) -> None:
    e = sub.add_parser("export", help="the model for other tools (FMI 2.0 FMU)")
    kinds = e.add_subparsers(dest="export_kind", required=True)
    p = kinds.add_parser("fmu", help="FMI 2.0 FMU: Co-Simulation or Model Exchange")
    p.add_argument("--model", default=DEFAULT_MODEL, help="model name (see: shimmy models)")
    p.add_argument(
        "--preset", help="named parameter set of the model (see: shimmy models -v), before --set"
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a parameter (edge name and unit, e.g. caster_deg=2)",
    )
    p.add_argument(
        "--calibration",
        metavar="FILE.json",
        help="apply the fitted values of a calibration (shimmy calibrate --json) before --set",
    )
    p.add_argument("--out", required=True, metavar="FILE.fmu", help="the FMU to write")
    p.add_argument(
        "--kind",
        choices=("cs", "me"),
        default="cs",
        help="cs (the default): Co-Simulation, RK4 at 1 ms inside the FMU; me: Model Exchange",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_export_fmu)
