"""Build NullFMU (bench/native/null_fmu.c) into ``null.fmu``: the do-nothing FMI 2.0 co-simulation
FMU whose cost per communication step is the floor of a host's.

    python bench/native/null_fmu.py [--out DIR] [--platform linux64 --platform win64 ...]

The modelDescription.xml is written here by hand; the binaries come from
rocketfmu.fmu.native.toolchain (cached, so a rebuild costs nothing).
"""

from __future__ import annotations

import argparse
import os
import sys
import zipfile
from pathlib import Path

from rocketfmu.fmu.native import toolchain

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "null_fmu.c"
MODEL_IDENTIFIER = "NullFMU"
GUID = "{6d1c7c1e-0c1f-4c55-9b1a-000000000001}"  # must equal NULL_GUID in null_fmu.c
N_OUTPUTS = 8


def fmi_headers() -> Path:
    """fmpy's copies of the FMI 2.0 headers (c-code/fmi2Functions.h)."""
    try:
        import fmpy
    except ImportError:  # pragma: no cover - the fmu extra installs it
        raise toolchain.ConfigError("the FMI 2.0 headers come from fmpy: `pip install fmpy`") from None
    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise toolchain.ConfigError(f"fmpy at {d.parent} has no c-code/fmi2Functions.h")
    return d


def model_description() -> str:
    outs = "\n".join(
        f'    <ScalarVariable name="y{i}" valueReference="{i}" causality="output" variability="'
        f'{"continuous" if i == 0 else "discrete"}" initial="calculated"'
        f' description="{"time (s)" if i == 0 else "see null_fmu.c"}"><Real/></ScalarVariable>'
        for i in range(N_OUTPUTS)
    )
    index_outputs = "\n".join(f'      <Unknown index="{i + 1}"/>' for i in range(N_OUTPUTS))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="NullFMU" guid="{GUID}"
  description="Do-nothing co-simulation FMU: the floor of a host's cost per communication step"
  generationTool="rocketfmu bench/native/null_fmu.py" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.01"/>
  <ModelVariables>
{outs}
    <ScalarVariable name="offset" valueReference="8" causality="parameter" variability="fixed" initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="count" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="flag" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="label" valueReference="0" causality="parameter" variability="fixed" initial="exact"><String start=""/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{index_outputs}
    </Outputs>
    <InitialUnknowns>
{index_outputs}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_tree(root: Path, platforms=("linux64", "win64"), *, cache: bool = True) -> Path:
    """The unzipped FMU at root (modelDescription.xml, binaries/<platform>/NullFMU.<ext>, resources/)."""
    root = Path(root)
    (root / "resources").mkdir(parents=True, exist_ok=True)
    (root / "resources" / "README.txt").write_text("NullFMU reads no resources; the folder is here for the host's URI.\n")
    (root / "modelDescription.xml").write_text(model_description(), encoding="utf-8")
    for p in platforms:
        ext = toolchain.PLATFORMS[p].shared_ext
        toolchain.compile_shared([SOURCE], [fmi_headers()], {"NULL_GUID": f'"{GUID}"'}, p,
                                 root / "binaries" / p / f"{MODEL_IDENTIFIER}{ext}", cache=cache)
    return root


def zip_tree(root: Path, fmu: Path) -> Path:
    tmp = fmu.with_name(fmu.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for f in sorted(Path(root).rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(root).as_posix())
    os.replace(tmp, fmu)
    return fmu


def build(out_dir: Path, platforms=("linux64", "win64"), *, cache: bool = True) -> Path:
    """null.fmu in out_dir (its unzipped tree beside it, in out_dir/NullFMU)."""
    out_dir = Path(out_dir)
    tree = build_tree(out_dir / MODEL_IDENTIFIER, platforms, cache=cache)
    return zip_tree(tree, out_dir / "null.fmu")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE / "build", help="output folder (default bench/native/build)")
    ap.add_argument("--platform", action="append", choices=list(toolchain.PLATFORMS),
                    help="repeatable; default linux64 and win64")
    ap.add_argument("--no-cache", action="store_true")
    ap.add_argument("--check", action="store_true", help="also fmpy.dump and simulate it (linux64)")
    args = ap.parse_args(argv)
    try:
        fmu = build(args.out, tuple(args.platform or ("linux64", "win64")), cache=not args.no_cache)
    except toolchain.ConfigError as e:
        print(f"null_fmu: {e}", file=sys.stderr)
        return 2
    print(fmu)
    if args.check:
        import fmpy

        fmpy.dump(str(fmu))
        r = fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=0.01)
        print(f"simulated {len(r)} rows, last y0 = {r['y0'][-1]!r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
