"""Case files: TOML -> validated, frozen dataclasses.

Every problem is reported as a CaseError with one sentence naming the file and
the key, e.g. "cases/x.toml: [material] E must be > 0 (got -1.0)".
The full list of keys, with defaults, is in README.md ("Case file reference").
"""

import dataclasses
import os

from ..core import polynomial, rbf, volumetric
from ..core.geometry import SIDES, Box, NodeSetRule, sides
from .case_spec import (Case, ContactSpec, DisplacementBC, ExactSpec, FormulationSpec, MaterialSpec,  # noqa: F401
                        NodesSpec,
                        NonlinearSpec, OutputSpec, QuadratureSpec, RpimSpec, SolverSpec, TractionBC)
from .toml_reader import Reader, pair, read_toml


def load_case(path):
    """Read and validate the case file `path`; raises CaseError."""
    fname = os.fspath(path)
    data = read_toml(fname)
    top = Reader(fname, "", data)
    base = os.path.dirname(os.path.abspath(fname))

    name = top.get("name", str, os.path.splitext(os.path.basename(fname))[0])
    if not name or any(c in name for c in "/\\") or name.startswith("."):
        top.fail(f"name must be a plain file name (got {name!r})")
    model = top.get("model", str, choices=("plane_stress", "plane_strain", "axisymmetric", "solid"))
    dim = 3 if model == "solid" else 2

    geometry = _geometry(Reader(fname, "geometry", top.get("geometry", dict)), dim)
    if model == "axisymmetric" and geometry.x0 < 0:
        top.fail(f"[geometry] x is the radius r in an axisymmetric model and must be >= 0 (got x = [{geometry.x0}, {geometry.x1}])")
    nodes = _nodes(Reader(fname, "nodes", top.get("nodes", dict)), base, dim)
    material = _material(Reader(fname, "material", top.get("material", dict)))
    rpim = _rpim(Reader(fname, "rpim", top.get("rpim", dict, {})), dim)
    quadrature = _quadrature(Reader(fname, "quadrature", top.get("quadrature", dict)), dim)
    sets = {}
    for set_name, table in top.get("sets", dict, {}).items():
        sets[set_name] = _node_set(Reader(fname, f"sets.{set_name}", table), geometry)
    exact_table = top.get("exact", dict, None)
    exact = None if exact_table is None else _exact(Reader(fname, "exact", exact_table), model)
    displacements = tuple(
        _displacement(Reader(fname, f"displacement #{i + 1}", t), sets, exact, dim)
        for i, t in enumerate(_array_of_tables(top, "displacement"))
    )
    tractions = tuple(
        _traction(Reader(fname, f"traction #{i + 1}", t), exact, dim)
        for i, t in enumerate(_array_of_tables(top, "traction"))
    )
    solver = _solver(Reader(fname, "solver", top.get("solver", dict, {})))
    formulation = _formulation(Reader(fname, "formulation", top.get("formulation", dict, {})), quadrature, model)
    nl_table = top.get("nonlinear", dict, None)
    if nl_table is not None and material.law == "linear_elastic":
        top.fail("[nonlinear] is for a finite-strain law: set [material] law = \"neo_hookean\" or remove it")
    nonlinear = _nonlinear(Reader(fname, "nonlinear", nl_table or {}))
    if material.law == "neo_hookean" and model in ("plane_stress", "solid"):
        top.fail("[material] law = \"neo_hookean\" needs model = \"plane_strain\" or \"axisymmetric\" "
                 "(3D finite strain is not implemented yet)")
    contact_table = top.get("contact", dict, None)
    contact = None
    if contact_table is not None:
        if material.law != "neo_hookean" or model != "axisymmetric":
            top.fail("[contact] needs [material] law = \"neo_hookean\" and model = \"axisymmetric\"")
        contact = _contact(Reader(fname, "contact", contact_table), sets)
    output = _output(Reader(fname, "output", top.get("output", dict, {})), name, dim)
    top.done()
    if not displacements:
        top.fail("no [[displacement]] condition: the stiffness matrix would be singular")
    m = {"none": 0, "linear": 1 + dim, "quadratic": (dim + 1) * (dim + 2) // 2}[rpim.polynomial]
    if rpim.n_support < max(m + 1, 3):
        top.fail(
            f"[rpim] n_support = {rpim.n_support} cannot hold the {m} '{rpim.polynomial}' "
            f"polynomial terms (needs at least {max(m + 1, 3)})"
        )
    return Case(name, fname, model, geometry, nodes, material, rpim, quadrature, sets,
                displacements, tractions, exact, solver, output, formulation, nonlinear, contact)


def _formulation(fr, quadrature, model):  # noqa: C901
    """[formulation]: displacement-only, or projected (condensed or mixed solve)."""
    ftype = fr.get("type", str, "displacement", choices=("displacement", "projected"))
    fcells = fr.get("cells", ("list", int, len(quadrature.cells)), None) if ftype == "projected" else None
    frefine = fr.get("refine_to", float, None) if ftype == "projected" else None
    fsolve = fr.get("solve", str, "condensed", choices=("condensed", "mixed")) if ftype == "projected" else "condensed"
    fpoint = fr.get("point_bulk", float, volumetric.POINT_BULK) if ftype == "projected" else volumetric.POINT_BULK
    fcondensed = (fr.get("condensed_bulk", float, volumetric.CONDENSED_BULK) if fsolve == "mixed"
                  else volumetric.CONDENSED_BULK)
    fr.done()
    for key, value in (("point_bulk", fpoint), ("condensed_bulk", fcondensed)):
        if value < 0:
            fr.fail(f"[formulation] {key} must be >= 0 (got {value})")
    if frefine is not None:
        if fcells is not None:
            fr.fail("[formulation] give either cells or refine_to, not both")
        if quadrature.scheme == "gauss" or quadrature.refine_to is None or frefine < quadrature.refine_to:
            fr.fail("[formulation] refine_to needs [quadrature] scheme = \"smoothed\" (or \"consistent_gauss\") with a refine_to "
                    "no larger than it (the smoothing cells must refine the volumetric ones)")
    if fcells is not None and min(fcells) < 1:
        fr.fail(f"[formulation] cells must be >= 1 in each direction (got {list(fcells)})")
    formulation = FormulationSpec(ftype, fcells or quadrature.cells, frefine, fsolve, fpoint, fcondensed)
    if formulation.type == "projected" and model == "plane_stress":
        fr.fail("[formulation] type = \"projected\" needs model = \"plane_strain\" or \"axisymmetric\" "
                "(plane stress has no incompressibility constraint)")
    return formulation


def _array_of_tables(top, key):
    value = top.get(key, ("list", dict, None), ())
    return value


def _geometry(r, dim):
    expected = "rectangle" if dim == 2 else "box"
    kind = r.get("type", str, expected, choices=("rectangle", "box"))
    if kind != expected:
        r.fail(f"[geometry] type = {kind!r} does not fit a {dim}D model: use type = {expected!r}")
    names = "xyz"[:dim]
    spans = [r.get(a, pair(float)) for a in names]
    r.done()
    if not all(s[1] > s[0] for s in spans):
        got = ", ".join(f"{a} = {list(s)}" for a, s in zip(names, spans))
        r.fail(f"[geometry] {', '.join(names)} must be increasing intervals (got {got})")
    return Box(tuple(s[0] for s in spans), tuple(s[1] for s in spans))


def _nodes(r, base, dim=2):
    gen = r.get("generator", str, choices=("grid", "jittered", "graded", "expanding", "quadtree", "octree", "file"))
    if gen == "file":
        path = r.get("file", str)
        dataset = r.get("dataset", str, "nodes")
        r.done()
        full = path if os.path.isabs(path) else os.path.join(base, path)
        if not os.path.isfile(full):
            r.fail(f"[nodes] file {path!r} not found (looked for {full})")
        if not full.endswith((".csv", ".h5", ".hdf5")):
            r.fail(f"[nodes] file {path!r} must be .csv, .h5 or .hdf5")
        return NodesSpec(gen, file=full, dataset=dataset)
    if dim == 3 and gen not in ("grid", "jittered", "file", "octree"):
        r.fail(f"[nodes] generator {gen!r} is 2D only; a 3D model takes 'grid', 'jittered', 'octree' or 'file'")
    if dim == 2 and gen == "octree":
        r.fail("[nodes] generator 'octree' is 3D; a 2D model takes 'quadtree'")
    if gen in ("quadtree", "octree"):
        h0 = r.get("h0", float)
        slope = r.get("slope", float)
        focus = r.get("focus", ("list", ("list", float, dim), None))
        h_max = r.get("h_max", float, None)
        r.done()
        if h0 <= 0 or slope < 0 or not focus or (h_max is not None and h_max < h0):
            r.fail(f"[nodes] {gen} needs h0 > 0, slope >= 0, h_max >= h0 and at least one focus point")
        return NodesSpec(gen, h0=(h0, h0), slope=slope, focus=focus, h_max=h_max)
    if gen == "expanding":
        h0 = r.get("h0", pair(float))
        fine = r.get("fine", pair(float), (0.0, 0.0))
        growth = r.get("growth", pair(float))
        toward = r.get("toward", ("list", str, None))
        jitter = r.get("jitter", float, 0.0)
        seed = r.get("seed", int, 0)
        r.done()
        if min(h0) <= 0 or min(growth) < 1.0 or min(fine) < 0:
            r.fail("[nodes] expanding needs h0 > 0, fine >= 0 and growth >= 1")
        if not 0.0 <= jitter < 0.5:
            r.fail(f"[nodes] jitter must be in [0, 0.5) (got {jitter})")
        _check_sides(r, toward)
        return NodesSpec(gen, h0=h0, fine=fine, growth=growth, toward=toward, jitter=jitter, seed=seed)
    n = r.get("n", ("list", int, dim))
    if min(n) < 2:
        r.fail(f"[nodes] n must be at least 2 in each direction (got {list(n)})")
    jitter, seed, ratio, toward = 0.25, 0, (1.0, 1.0), ()
    if gen == "jittered":
        jitter = r.get("jitter", float, 0.25)
        seed = r.get("seed", int, 0)
        if not 0.0 <= jitter < 0.5:
            r.fail(f"[nodes] jitter must be in [0, 0.5) (got {jitter})")
    if gen == "graded":
        ratio = r.get("ratio", pair(float))
        toward = r.get("toward", ("list", str, None))
        jitter = r.get("jitter", float, 0.0)
        seed = r.get("seed", int, 0)
        if not 0.0 <= jitter < 0.5:
            r.fail(f"[nodes] jitter must be in [0, 0.5) (got {jitter})")
        if min(ratio) <= 0:
            r.fail(f"[nodes] ratio must be > 0 (got {list(ratio)})")
        _check_sides(r, toward)
    r.done()
    return NodesSpec(gen, n=n, jitter=jitter, seed=seed, ratio=ratio, toward=toward)


def _check_sides(r, toward):
    """[nodes] toward must list 2D sides."""
    for side in toward:
        if side not in SIDES:
            r.fail(f"[nodes] toward entries must be sides {SIDES} (got {side!r})")


def _material(r):
    E = r.get("E", float)
    nu = r.get("nu", float)
    law = r.get("law", str, "linear_elastic", choices=("linear_elastic", "neo_hookean"))
    r.done()
    if E <= 0:
        r.fail(f"[material] E must be > 0 (got {E})")
    if not -1.0 < nu < 0.5:
        r.fail(f"[material] nu must lie in (-1, 0.5) (got {nu})")
    return MaterialSpec(E, nu, law)


def _contact(r, sets):
    spec = ContactSpec(set=r.get("set", str), radius=r.get("radius", float), face_y=r.get("face_y", float),
                       travel=r.get("travel", float), penalty=r.get("penalty", float, 1e3),
                       edge_radius=r.get("edge_radius", float, 0.0))
    r.done()
    if spec.set not in sets:
        r.fail(f"[contact] set {spec.set!r} is not defined in [sets]")
    if spec.radius <= 0 or spec.penalty <= 0:
        r.fail("[contact] radius and penalty must be > 0")
    if not 0.0 <= spec.edge_radius < spec.radius:
        r.fail(f"[contact] edge_radius must lie in [0, radius) (got {spec.edge_radius})")
    return spec


def _nonlinear(r):
    d = NonlinearSpec()
    spec = NonlinearSpec(
        steps=r.get("steps", int, d.steps), max_cutbacks=r.get("max_cutbacks", int, d.max_cutbacks),
        rtol=r.get("rtol", float, d.rtol), atol=r.get("atol", float, d.atol), stol=r.get("stol", float, d.stol),
        max_it=r.get("max_it", int, d.max_it),
        line_search=r.get("line_search", str, d.line_search, choices=("bt", "basic", "l2", "cp")),
        linear_rtol=r.get("linear_rtol", float, d.linear_rtol))
    r.done()
    if spec.steps < 1 or spec.max_cutbacks < 0 or spec.max_it < 1:
        r.fail("[nonlinear] steps and max_it must be >= 1, max_cutbacks >= 0")
    if spec.rtol <= 0 or spec.atol < 0 or spec.stol < 0 or not 0 < spec.linear_rtol < 1:
        r.fail("[nonlinear] rtol must be > 0, atol and stol >= 0, linear_rtol in (0, 1)")
    return spec


# support rule and size by dimension; 3D: the best error per second of the bent-bar
# sweep (README "3D solids"; 2D's radius 2.5 would hold ~180 nodes per 3D support)
SUPPORT_DEFAULTS = {2: ("radius", 9), 3: ("nearest", 16)}


def _rpim(r, dim=2):
    basis = r.get("basis", str, "multiquadric", choices=("multiquadric", "gaussian", "thin_plate_spline"))
    defaults = {**rbf.DEFAULTS["multiquadric"], **rbf.DEFAULTS["thin_plate_spline"], **rbf.DEFAULTS[basis]}
    alpha_c = r.get("alpha_c", float, defaults["alpha_c"])
    q = r.get("q", float, defaults["q"])
    eta = r.get("eta", float, defaults["eta"])
    poly = r.get("polynomial", str, "linear", choices=tuple(polynomial.TERMS))
    support = r.get("support", str, SUPPORT_DEFAULTS[dim][0], choices=("nearest", "radius"))
    n_support = r.get("n_support", int, SUPPORT_DEFAULTS[dim][1])
    alpha_s = r.get("alpha_s", float, 2.5)
    r.done()
    if alpha_c < 0 or (basis == "gaussian" and alpha_c == 0):
        r.fail(f"[rpim] alpha_c must be {'> 0' if basis == 'gaussian' else '>= 0'} (got {alpha_c})")
    if basis == "multiquadric" and q == int(q) and q >= 0:
        r.fail(f"[rpim] q must not be a non-negative integer (got {q}): the basis would be a polynomial")
    if basis == "thin_plate_spline" and (eta <= 2 or (eta == int(eta) and int(eta) % 2 == 0)):
        r.fail(f"[rpim] eta must be > 2 and not an even integer (got {eta})")
    if alpha_s <= 0:
        r.fail(f"[rpim] alpha_s must be > 0 (got {alpha_s})")
    return RpimSpec(basis, alpha_c, q, eta, poly, support, n_support, alpha_s)


def _quadrature(r, dim=2):
    cells = r.get("cells", ("list", int, dim))
    scheme = r.get("scheme", str, "gauss", choices=("gauss", "smoothed", "consistent_gauss"))
    order, subcells, refine_to = 4, 2, None
    if scheme == "gauss":
        order = r.get("order", int, 4)
        edge_order = r.get("edge_order", int, order)
    else:
        if scheme == "consistent_gauss":
            order = r.get("order", int, 2)
        refine_to = r.get("refine_to", float, None)
        subcells = r.get("subcells", int, 1 if refine_to is not None else 2)
        edge_order = r.get("edge_order", int, 2)
    r.done()
    if refine_to is not None and refine_to <= 0:
        r.fail(f"[quadrature] refine_to must be > 0 (got {refine_to})")
    if min(cells) < 1:
        r.fail(f"[quadrature] cells must be >= 1 in each direction (got {list(cells)})")
    for key, v in (("order", order), ("edge_order", edge_order), ("subcells", subcells)):
        if not 1 <= v <= 20:
            r.fail(f"[quadrature] {key} must be between 1 and 20 (got {v})")
    return QuadratureSpec(cells, scheme, order, subcells, edge_order, refine_to)


def _node_set(r, geometry):
    side = r.get("side", str, None, choices=sides(geometry.dim) + ("boundary",))
    axes = "xyz"[:geometry.dim]
    keys = [a + s for s in ("", "_min", "_max") for a in axes] + (["r_max"] if geometry.dim == 3 else [])
    vals = {k: r.get(k, float, None) for k in keys + ["tolerance"]}
    r.done()
    if side is None and all(v is None for k, v in vals.items() if k != "tolerance"):
        r.fail(f"[{r.where}] needs at least one condition (side, {', '.join(keys)})")
    if vals["tolerance"] is not None and vals["tolerance"] < 0:
        r.fail(f"[{r.where}] tolerance must be >= 0 (got {vals['tolerance']})")
    return NodeSetRule(side=side, **vals)


# exact solutions of one parameter: type -> (its key, the model it is valid for)
ONE_PARAMETER_EXACT = {"lame": ("pressure", "axisymmetric"), "bending": ("curvature", "solid")}


def _exact(r, model):
    kind = r.get("type", str, choices=("timoshenko", "linear", "lame", "bending"))
    if kind in ONE_PARAMETER_EXACT:  # lame (pressure), bending (curvature): one model each
        key, needs = ONE_PARAMETER_EXACT[kind]
        value = r.get(key, float)
        r.done()
        if model != needs:
            r.fail(f"[exact] type '{kind}' needs model = \"{needs}\"")
        return ExactSpec(kind, **{key: value})
    if kind == "timoshenko":
        if model in ("axisymmetric", "solid"):
            r.fail("[exact] type 'timoshenko' needs a plane model")
        P = r.get("P", float)
        r.done()
        return ExactSpec(kind, P=P)
    dim = 3 if model == "solid" else 2
    coefficients = tuple(r.get(f"u{a}", ("list", float, dim + 1)) for a in "xyz"[:dim])
    r.done()
    return ExactSpec(kind, coefficients=coefficients)


def _displacement(r, sets, exact, dim=2):
    set_name = r.get("set", str)
    ux = r.get("ux", float, None)
    uy = r.get("uy", float, None)
    uz = r.get("uz", float, None) if dim == 3 else None
    use_exact = r.get("exact", bool, False)
    r.done()
    if set_name not in sets:
        known = ", ".join(sorted(sets)) or "none defined"
        r.fail(f"[{r.where}] set {set_name!r} is not a node set under [sets] (known: {known})")
    if use_exact and exact is None:
        r.fail(f"[{r.where}] exact = true needs an [exact] table")
    names = "ux/uy" if dim == 2 else "ux/uy/uz"
    if use_exact and (ux is not None or uy is not None or uz is not None):
        r.fail(f"[{r.where}] give either exact = true or {names} values, not both")
    if not use_exact and ux is None and uy is None and uz is None:
        r.fail(f"[{r.where}] prescribes nothing: give {names.replace('/', ', ')} or exact = true")
    return DisplacementBC(set_name, ux, uy, use_exact, uz)


def _traction(r, exact, dim=2):
    side = r.get("side", str, choices=sides(dim))
    value = r.get("value", ("list", float, dim), None)
    use_exact = r.get("exact", bool, False)
    r.done()
    if use_exact and exact is None:
        r.fail(f"[{r.where}] exact = true needs an [exact] table")
    if use_exact == (value is not None):
        r.fail(f"[{r.where}] give exactly one of value = [{', '.join('t' + a for a in 'xyz'[:dim])}] or exact = true")
    return TractionBC(side, value, use_exact)


def _solver(r):
    spec = SolverSpec(
        ksp_type=r.get("ksp_type", str, "cg"),
        pc_type=r.get("pc_type", str, "gamg"),
        rtol=r.get("rtol", float, 1e-10),
        atol=r.get("atol", float, 1e-50),
        max_it=r.get("max_it", int, 2000),
        petsc_options=r.get("petsc_options", dict, {}),
    )
    r.done()
    for k, v in spec.petsc_options.items():
        if k.startswith("-"):
            r.fail(f"[solver.petsc_options] write option names without the leading '-' (got {k!r})")
        if not isinstance(v, (str, int, float, bool)):
            r.fail(f"[solver.petsc_options] {k} must be a string, number or boolean")
    if spec.rtol <= 0 or spec.max_it < 1:
        r.fail("[solver] rtol must be > 0 and max_it >= 1")
    return spec


def _output(r, name, dim=2):
    spec = OutputSpec(
        directory=r.get("directory", str, os.path.join("output", name)),
        vtk=r.get("vtk", bool, True),
        hdf5=r.get("hdf5", bool, True),
        xdmf=r.get("xdmf", bool, None),
        probes=r.get("probes", ("list", ("list", float, dim), None), ()),
        symmetry_factor=r.get("symmetry_factor", float, 1.0),
        mirror=r.get("mirror", ("list", str, None), ()) if dim == 3 else (),
    )
    r.done()
    if spec.xdmf and not spec.hdf5:
        r.fail("[output] xdmf = true needs hdf5 = true (the XDMF file describes the HDF5 file's fields)")
    spec = dataclasses.replace(spec, xdmf=spec.hdf5 if spec.xdmf is None else spec.xdmf)
    for side in spec.mirror:
        if side not in sides(dim):
            r.fail(f"[output] mirror entries must be sides {sides(dim)} (got {side!r})")
    if spec.symmetry_factor <= 0:
        r.fail(f"[output] symmetry_factor must be > 0 (got {spec.symmetry_factor})")
    return spec
