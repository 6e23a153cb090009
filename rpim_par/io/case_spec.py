"""The validated contents of a case file (io.case.load_case), as frozen dataclasses."""

from dataclasses import dataclass, field

from ..core import rbf, volumetric
from ..core.geometry import Rectangle


@dataclass(frozen=True)
class NodesSpec:
    generator: str
    n: tuple = None
    jitter: float = 0.25
    seed: int = 0
    ratio: tuple = (1.0, 1.0)
    toward: tuple = ()
    h0: tuple = None
    fine: tuple = (0.0, 0.0)
    growth: tuple = (1.0, 1.0)
    slope: float = None
    focus: tuple = None
    h_max: float = None
    file: str = None
    dataset: str = "nodes"


@dataclass(frozen=True)
class MaterialSpec:
    E: float
    nu: float
    law: str = "linear_elastic"  # or "neo_hookean" (finite strain, core.hyperelastic)


@dataclass(frozen=True)
class NonlinearSpec:
    """[nonlinear]: load stepping and Newton (SNES) settings of a finite-strain law."""

    steps: int = 10  # equal load steps of the prescribed displacements and tractions
    max_cutbacks: int = 6  # halvings of a failed step before giving up
    rtol: float = 1e-9  # SNES: residual norm relative to the step's first
    atol: float = 1e-10  # SNES: residual norm relative to the norm of the internal force (with reactions)
    stol: float = 1e-10  # SNES: converged when the Newton update is below stol * |u| (the round-off floor)
    max_it: int = 12  # Newton iterations per step (then the step is cut back)
    line_search: str = "l2"  # SNES line search ("bt", "basic", "l2", "cp"); measured in benchmarks/newton_options.sh
    linear_rtol: float = 1e-5  # KSP rtol of each Newton step (inexact Newton; measured there too)


@dataclass(frozen=True)
class RpimSpec:
    basis: str = "multiquadric"
    alpha_c: float = None
    q: float = rbf.DEFAULTS["multiquadric"]["q"]
    eta: float = rbf.DEFAULTS["thin_plate_spline"]["eta"]
    polynomial: str = "linear"
    support: str = "radius"
    n_support: int = 9
    alpha_s: float = 2.5


@dataclass(frozen=True)
class QuadratureSpec:
    cells: tuple
    scheme: str = "gauss"
    order: int = 4
    subcells: int = 2
    edge_order: int = 4
    refine_to: float = None


@dataclass(frozen=True)
class DisplacementBC:
    set: str
    ux: float = None
    uy: float = None
    exact: bool = False
    uz: float = None

    @property
    def components(self):
        """((component, value), ...) of the prescribed components."""
        return tuple((c, v) for c, v in enumerate((self.ux, self.uy, self.uz)) if v is not None)


@dataclass(frozen=True)
class TractionBC:
    side: str
    value: tuple = None
    exact: bool = False


@dataclass(frozen=True)
class ExactSpec:
    type: str
    P: float = None
    coefficients: tuple = None
    pressure: float = None
    curvature: float = None


@dataclass(frozen=True)
class SolverSpec:
    ksp_type: str = "cg"
    pc_type: str = "gamg"
    rtol: float = 1e-10
    atol: float = 1e-50
    max_it: int = 2000
    petsc_options: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FormulationSpec:
    type: str = "displacement"
    cells: tuple = None  # projected: grid of volumetric cells (default: the background cells)
    refine_to: float = None  # projected, smoothed with refine_to: quadtree volumetric cells
    solve: str = "condensed"  # projected: "condensed" (SPD, u only) or "mixed" (u and cell pressures)
    point_bulk: float = volumetric.POINT_BULK  # projected: bulk modulus kept at the points, in shear moduli
    condensed_bulk: float = volumetric.CONDENSED_BULK  # mixed: cell bulk modulus condensed into the u block (shear moduli)


@dataclass(frozen=True)
class ContactSpec:
    """[contact]: frictionless contact with a rigid cylindrical punch, its edge rounded
    or sharp (core.contact)."""

    set: str  # candidate nodes (the free surface around the punch)
    radius: float  # the side wall r = radius
    face_y: float  # the punch face at t = 0 ...
    travel: float  # ... moves by travel * t
    penalty: float = 1e3  # penalty stiffness in mean diagonals of the tangent
    edge_radius: float = 0.0  # the punch edge rounded with this radius (0: sharp)


@dataclass(frozen=True)
class OutputSpec:
    directory: str = None
    vtk: bool = True
    hdf5: bool = True
    xdmf: bool = True  # <name>.xdmf beside the HDF5 file (default: when hdf5 is true)
    probes: tuple = ()
    symmetry_factor: float = 1.0  # the full body's reactions = this x the model's (e.g. 4 for a quarter)
    mirror: tuple = ()  # 3D: sides that are symmetry planes; <name>_full.vtu holds the body reflected across them


@dataclass(frozen=True)
class Case:
    name: str
    path: str
    model: str
    geometry: Rectangle
    nodes: NodesSpec
    material: MaterialSpec
    rpim: RpimSpec
    quadrature: QuadratureSpec
    sets: dict
    displacements: tuple
    tractions: tuple
    exact: ExactSpec
    solver: SolverSpec
    output: OutputSpec
    formulation: FormulationSpec = FormulationSpec()
    nonlinear: NonlinearSpec = NonlinearSpec()
    contact: ContactSpec = None
