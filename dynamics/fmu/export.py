"""Build an FMI 2.0 FMU (Co-Simulation or Model Exchange) of a model and a parameter set.

The archive holds ``modelDescription.xml``, the C sources in ``sources/`` (the generated model,
the FMI wrapper and the FMI 2.0 headers with their licence), the Linux x86_64 shared library in
``binaries/linux64/`` (compiled with gcc at export time, no -march: it runs on any x86_64) and
``resources/provenance.json`` (project version, model, equations' fingerprint, parameter set,
calibration). Everything is built in a temporary directory and the archive moved into place
at the end: a failed export leaves nothing behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
import time
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..csim import source_hash
from ..identity import project_version
from ..model import Model
from ..params import ParamSet
from ..simulate import DT
from .codegen import model_sources
from .description import SOURCE_FILES, model_description
from .errors import CompilerNotFoundError, FmuExportError
from .variables import variable_table

__all__ = ["FmuInfo", "KINDS", "CFLAGS", "export_fmu", "find_compiler"]

#: FMU kinds: Co-Simulation, Model Exchange.
KINDS = ("cs", "me")
#: Flags of the FMU's binary: portable (no -march), no FMA contraction, hidden model symbols.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-shared",
    "-fno-math-errno",
    "-ffp-contract=off",
    "-fvisibility=hidden",
)
_HERE = Path(__file__).parent
_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


@dataclass(frozen=True)
class FmuInfo:
    """What an export wrote: the FMU's path, size (bytes), kind, GUID, variable count and
    wall time of the export (s)."""

    path: Path
    size_bytes: int
    kind: str
    guid: str
    variables: int
    seconds: float


def find_compiler() -> str:
    """The C compiler: ``CC`` (a name on the PATH or a path), else gcc, else cc; raises
    :class:`CompilerNotFoundError` when there is none."""
    cc = os.environ.get("CC")
    if cc:
        found = shutil.which(cc)
        if not found:
            raise CompilerNotFoundError(f"CC={cc} is not an executable C compiler")
        return found
    found = shutil.which("gcc") or shutil.which("cc")
    if not found:
        raise CompilerNotFoundError(
            "no C compiler found (install gcc or set CC): the FMU's binary is compiled at export"
        )
    return found


def _describe(model: Model, prov: Mapping[str, Any], kind: str) -> str:
    what = "Co-Simulation (RK4 at 1 ms)" if kind == "cs" else "Model Exchange"
    parts = [f"shimmy {prov['version']}: {model.title} ({model.name}), FMI 2.0 {what}"]
    if prov.get("preset"):
        parts.append(f"preset {prov['preset']}")
    if prov.get("overrides"):
        parts.append("set " + ", ".join(f"{k}={v:g}" for k, v in prov["overrides"].items()))
    cal = prov.get("calibration")
    if cal:
        vals = ", ".join(f"{k}={v:g}" for k, v in cal.get("values", {}).items())
        parts.append(f"calibration {cal.get('source', '')}: {vals}".replace(" :", ":"))
    return "; ".join(parts)


def export_fmu(
    model: Model,
    ps: ParamSet,
    out: str | os.PathLike,
    kind: str = "cs",
    preset: str | None = None,
    overrides: Mapping[str, float] | None = None,
    calibration: Mapping[str, Any] | None = None,
) -> FmuInfo:
    """Write an FMU of ``model`` with the parameter set ``ps`` (its values are the parameters'
    start values) to ``out``. preset, overrides (edge names) and calibration ({"source": text,
    "values": {edge name: value}}) are recorded as provenance; ``ps`` already has them applied.
    Raises :class:`FmuExportError` (:class:`CompilerNotFoundError` without a compiler)."""
    t0 = time.perf_counter()
    if kind not in KINDS:
        raise FmuExportError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    out = Path(out)
    if out.suffix != ".fmu":
        raise FmuExportError(f"{out}: the FMU's file name must end in .fmu")
    if not out.parent.is_dir():
        raise FmuExportError(f"{out.parent}: no such directory")
    cc = find_compiler()
    table = variable_table(model, ps, with_states=(kind == "me"))
    prov = {
        "project": "shimmy",
        "version": project_version(),
        "model": model.name,
        "model_title": model.title,
        "equations_fingerprint": source_hash(model),
        "kind": kind,
        "integrator": f"classical RK4, step {DT:g} s" if kind == "cs" else "the importer's",
        "preset": preset,
        "overrides": dict(overrides or {}),
        "calibration": dict(calibration) if calibration else None,
        "parameters": ps.edge_dict(),
    }
    # the GUID names the content: same model, parameters, kind and code -> same GUID
    seed = json.dumps(prov, sort_keys=True) + (_HERE / "fmi2_wrapper.c").read_text()
    guid = "{" + str(uuid.UUID(hashlib.sha256(seed.encode()).hexdigest()[:32])) + "}"
    sources = model_sources(model, ps, table, guid, kind)
    xml = model_description(
        model.name,
        model.title,
        _describe(model, prov, kind),
        guid,
        f"shimmy {prov['version']}",
        table,
        kind,
    )
    with tempfile.TemporaryDirectory(prefix="shimmy-fmu-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text)
        shutil.copy(_HERE / "fmi2_wrapper.c", src)
        for h in _HEADERS:
            shutil.copy(_HERE / "include" / h, src)
        shutil.copy(_HERE / "include" / "LICENSE.txt", src / "LICENSE-fmi2-headers.txt")
        lib = Path(tmp) / f"{model.name}.so"
        cmd = [cc, *CFLAGS, "-I", str(src), "-o", str(lib)]
        cmd += [str(src / f) for f in SOURCE_FILES] + ["-lm"]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            raise CompilerNotFoundError(f"cannot run the C compiler {cc}: {exc}") from None
        if proc.returncode != 0:
            raise FmuExportError(f"compiling the FMU's binary failed:\n{proc.stderr[-2000:]}")
        part = out.with_name(f".{out.name}.{os.getpid()}.part")
        try:
            with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as zf:
                zf.writestr("modelDescription.xml", xml)
                zf.write(lib, f"binaries/linux64/{model.name}.so")
                for f in sorted(src.iterdir()):
                    zf.write(f, f"sources/{f.name}")
                zf.writestr(
                    "resources/provenance.json", json.dumps(prov, indent=2, sort_keys=True) + "\n"
                )
            os.replace(part, out)
        except BaseException:
            part.unlink(missing_ok=True)
            raise
    return FmuInfo(
        out, out.stat().st_size, kind, guid, len(table.variables), time.perf_counter() - t0
    )
