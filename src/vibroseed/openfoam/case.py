"""An OpenFOAM case of the suction hole: steady, incompressible air (``simpleFoam``) with the
k-omega SST model, written from a scenario's ``[suction]`` keys.

**Flow and model.** An open 1 mm hole at 3 kPa passes air at about 50 m/s: Reynolds numbers
of a few thousand in the throat, where a sharp or conical entrance separates and forms a vena
contracta, and a slow sink flow outside. The SST model (Menter 1994) is the usual choice for
such internal flows with separation and adverse pressure gradients: it integrates through the
viscous sublayer where the mesh resolves it (``y+`` about 1 at the rim) and falls back to wall
functions where it does not, and it behaves near the laminar-turbulent transition no worse
than the alternatives a steady solver allows. The flow is transitional at these Reynolds
numbers, which no steady RANS model describes exactly: this is the model's main uncertainty,
and why the fitted coefficients, not the field's fine detail, carry into the metering runs.

**Boundaries** (patch names from :mod:`vibroseed.openfoam.mesh`): the far field at rest at
the room's pressure (``totalPressure`` 0), the plenum's open sides at the vacuum
(``totalPressure`` ``-dP / rho``, kinematic), the plate's face, cone, throat, underside and the
seed as no-slip walls, the wedge's two planes and the axis. Pressure is kinematic (p / rho)
as ``simpleFoam`` solves it.

**Outputs** the run writes (function objects): the flow through the vacuum and far-field
patches every iteration (``surfaceFieldValue`` of ``phi``), the force on the seed (``forces``,
pressure and viscous parts, with ``rhoInf`` the air density), the residuals, and at the end
the cell centres.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vibroseed.openfoam.mesh import Layout, block_mesh_dict

#: far-field turbulence: 1 % intensity of a 1 m/s breeze, and a length of a millimetre; the air
#: entering the hole is at rest, so these only need to be small and positive
FAR_K = 1.5e-4  # m^2/s^2
FAR_OMEGA = 12.0  # 1/s


@dataclass(frozen=True)
class Controls:
    """The solver's iteration budget: at most ``iterations``, run ``chunk`` at a time (the run
    stops after the first chunk that passes the convergence test,
    :func:`vibroseed.openfoam.readback.assess_run`), and the residuals at which OpenFOAM itself
    stops (initial residuals, as it normalises them)."""

    iterations: int = 4000
    chunk: int = 500
    p_residual: float = 1.0e-6
    turbulence_residual: float = 1.0e-6


def _header(cls: str, obj: str, location: str | None = None) -> str:
    loc = f' location "{location}";' if location else ""
    return f"FoamFile {{ version 2.0; format ascii; class {cls};{loc} object {obj}; }}\n"


#: the no-slip patches of the layouts (:mod:`vibroseed.openfoam.mesh`)
WALLS = ("plate", "cone", "throat", "underside", "chamber", "seed")


def _field(name: str, cls: str, dims: str, internal: str, open_bc: dict[str, str], wall_bc: str, seeded: bool) -> str:
    """A field file of ``0/``: the open patches' conditions (``open_bc``: far, vacuum), one
    condition for every wall (the seed's only with a seed), the wedge's planes and the axis."""
    walls = [w for w in WALLS if seeded or w != "seed"]
    body = [_header(cls, name, "0"), f"dimensions {dims};", f"internalField uniform {internal};", "boundaryField", "{"]
    body += [f"    {patch} {{ {bc} }}" for patch, bc in open_bc.items()]
    body += [f"    {w} {{ {wall_bc} }}" for w in walls]
    body += ["    front { type wedge; }", "    back { type wedge; }", '    "axis" { type empty; }', "}"]
    return "\n".join(body) + "\n"


def write_case(
    case: Path,
    layout: Layout,
    vacuum: float,
    air_density: float,
    air_viscosity: float,
    controls: Controls = Controls(),
) -> None:
    """Write the whole case into the folder ``case`` (created): mesh, fields, models, solver
    settings and the function objects. ``vacuum`` [Pa], ``air_density`` [kg/m^3],
    ``air_viscosity`` [Pa s]."""
    seeded = "seed" in layout.patches
    nu = air_viscosity / air_density
    p_vac = -vacuum / air_density
    (case / "system").mkdir(parents=True, exist_ok=True)
    (case / "constant").mkdir(exist_ok=True)
    (case / "0").mkdir(exist_ok=True)
    (case / "system" / "blockMeshDict").write_text(block_mesh_dict(layout))
    (case / "case.foam").write_text("")  # for ParaView
    far = "type totalPressure; p0 uniform 0;"
    files = {
        "p": _field(
            "p",
            "volScalarField",
            "[0 2 -2 0 0 0 0]",
            "0",
            {"far": far, "vacuum": f"type totalPressure; p0 uniform {p_vac:.10g};"},
            "type zeroGradient;",
            seeded,
        ),
        "U": _field(
            "U",
            "volVectorField",
            "[0 1 -1 0 0 0 0]",
            "(0 0 0)",
            {
                "far": "type pressureInletOutletVelocity; value uniform (0 0 0);",
                "vacuum": "type pressureInletOutletVelocity; value uniform (0 0 0);",
            },
            "type noSlip;",
            seeded,
        ),
        "k": _field(
            "k",
            "volScalarField",
            "[0 2 -2 0 0 0 0]",
            f"{FAR_K}",
            {
                "far": f"type inletOutlet; inletValue uniform {FAR_K}; value uniform {FAR_K};",
                "vacuum": f"type inletOutlet; inletValue uniform {FAR_K}; value uniform {FAR_K};",
            },
            f"type kqRWallFunction; value uniform {FAR_K};",
            seeded,
        ),
        "omega": _field(
            "omega",
            "volScalarField",
            "[0 0 -1 0 0 0 0]",
            f"{FAR_OMEGA}",
            {
                "far": f"type inletOutlet; inletValue uniform {FAR_OMEGA}; value uniform {FAR_OMEGA};",
                "vacuum": f"type inletOutlet; inletValue uniform {FAR_OMEGA}; value uniform {FAR_OMEGA};",
            },
            f"type omegaWallFunction; value uniform {FAR_OMEGA};",
            seeded,
        ),
        "nut": _field(
            "nut",
            "volScalarField",
            "[0 2 -1 0 0 0 0]",
            "0",
            {
                "far": "type calculated; value uniform 0;",
                "vacuum": "type calculated; value uniform 0;",
            },
            "type nutLowReWallFunction; value uniform 0;",
            seeded,
        ),
    }
    for name, text in files.items():
        (case / "0" / name).write_text(text)
    (case / "constant" / "transportProperties").write_text(
        _header("dictionary", "transportProperties") + f"transportModel Newtonian;\nnu {nu:.10g};\n"
    )
    (case / "constant" / "turbulenceProperties").write_text(
        _header("dictionary", "turbulenceProperties")
        + "simulationType RAS;\nRAS { RASModel kOmegaSST; turbulence on; printCoeffs off; }\n"
    )
    (case / "system" / "controlDict").write_text(control_dict(controls, seeded, air_density, controls.chunk))
    (case / "system" / "fvSchemes").write_text(FV_SCHEMES)
    (case / "system" / "fvSolution").write_text(_fv_solution(controls))


def control_dict(c: Controls, seeded: bool, air_density: float, end: int) -> str:
    """``system/controlDict``: iterate up to ``end`` from the latest written iteration."""
    forces = (
        f"""
    seedForce
    {{
        type forces; libs ("libforces.so"); patches (seed); rho rhoInf; rhoInf {air_density:.10g};
        CofR (0 0 0); writeControl timeStep; writeInterval 1; log false;
    }}"""
        if seeded
        else ""
    )
    flows = "".join(
        f"""
    flow_{patch}
    {{
        type surfaceFieldValue; libs ("libfieldFunctionObjects.so"); regionType patch; name {patch};
        operation sum; fields (phi); writeFields false; writeControl timeStep; writeInterval 1; log false;
    }}"""
        for patch in ("vacuum", "far")
    )
    return (
        _header("dictionary", "controlDict")
        + f"""application simpleFoam;
startFrom latestTime; startTime 0; stopAt endTime; endTime {end}; deltaT 1;
writeControl timeStep; writeInterval {c.chunk}; purgeWrite 1; writeFormat ascii; writePrecision 10;
writeCompression off; timeFormat general; timePrecision 8; runTimeModifiable false;
functions
{{{flows}{forces}
    residuals
    {{
        type solverInfo; libs ("libutilityFunctionObjects.so"); fields (p U k omega);
        writeControl timeStep; writeInterval 1;
    }}
    centres
    {{
        type writeCellCentres; libs ("libfieldFunctionObjects.so"); writeControl writeTime;
    }}
}}
"""
    )


FV_SCHEMES = (
    _header("dictionary", "fvSchemes")
    + """ddtSchemes { default steadyState; }
gradSchemes { default Gauss linear; grad(U) cellLimited Gauss linear 1; grad(k) cellLimited Gauss linear 1;
    grad(omega) cellLimited Gauss linear 1; }
divSchemes
{
    default none;
    div(phi,U) bounded Gauss linearUpwind grad(U);
    div(phi,k) bounded Gauss upwind;
    div(phi,omega) bounded Gauss upwind;
    div((nuEff*dev2(T(grad(U))))) Gauss linear;
}
laplacianSchemes { default Gauss linear limited corrected 0.5; }
interpolationSchemes { default linear; }
snGradSchemes { default limited corrected 0.5; }
wallDist { method meshWave; }
"""
)


def _fv_solution(c: Controls) -> str:
    return (
        _header("dictionary", "fvSolution")
        + f"""solvers
{{
    p {{ solver GAMG; smoother GaussSeidel; tolerance 1e-9; relTol 0.05; }}
    "(U|k|omega)" {{ solver smoothSolver; smoother symGaussSeidel; tolerance 1e-10; relTol 0.1; }}
}}
SIMPLE
{{
    nNonOrthogonalCorrectors 1; consistent yes;
    residualControl {{ p {c.p_residual:g}; "(k|omega)" {c.turbulence_residual:g}; }}
}}
relaxationFactors {{ equations {{ U 0.7; "(k|omega)" 0.5; }} fields {{ p 0.5; }} }}
"""
    )
