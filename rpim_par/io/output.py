"""Result files of a run (written on rank 0 only, each atomically: temporary name, then rename).

results["fields"] (and results["cells"], each step's "fields") are views of fields
that the ranks hold in parts (rpim_par.nodal_fields.RankZeroView): the HDF5 file is
filled range by range (rank 0 holds its own rows and one other rank's at a time);
fields[name] gathers the whole field, which the VTU files need (their cells join
every node).

<dir>/<name>.h5   HDF5 in the layout of docs/architecture.md ("HDF5 result layout")
<dir>/<name>.xdmf the HDF5 file's fields described for ParaView ([output] xdmf, io.xdmf)
<dir>/<name>.vtu  the same point fields for ParaView / pyvista (io.vtk: 3D through
                  pyvista, on hexahedra for grid and octree nodes, io.vtk_cells)
axisymmetric models also get, so that the full section is seen as in the paper:
<dir>/<name>_mirror.vtu  the section mirrored about the axis (r -> -r, u_r -> -u_r)
<dir>/<name>.pvd         a collection of both, for one load in ParaView
3D models with [output] mirror (symmetry planes, e.g. a quarter block) also get:
<dir>/<name>_full.vtu    the whole body: the model reflected across every listed plane
finite-strain runs (results["steps"]) also write every load step:
<dir>/<name>_step<k>.vtu (and _step<k>_mirror.vtu), and the .pvd is their time series
(timestep = the load factor t); <name>.vtu holds the last step.
"""

import os

import numpy as np

from ..errors import CaseError
from . import vtk, vtk_cells, xdmf


def _atomic(path, writer):
    """writer(tmp), then tmp renamed to `path`; tmp keeps the extension (pyvista picks
    its writer from it)."""
    root, ext = os.path.splitext(path)
    tmp = f"{root}.tmp{os.getpid()}{ext}"
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write(case, results, output_dir=None):
    """Write the enabled outputs of `case`; returns the list of paths written."""
    directory = output_dir or case.output.directory
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as e:
        raise CaseError(f"{case.path}: output directory {directory!r} cannot be created ({e.strerror})") from None
    written = []
    try:
        if case.output.hdf5:
            path = os.path.join(directory, f"{case.name}.h5")
            _atomic(path, lambda p: write_hdf5(p, case, results))
            written.append(path)
            if case.output.xdmf:
                described = os.path.join(directory, f"{case.name}.xdmf")
                _atomic(described, lambda p: xdmf.write_xdmf(p, path, case.name, _dataset_shapes(results),
                                                             results["stress_components"]))
                written.append(described)
        if case.output.vtk:
            written += _write_vtk_files(case, results, directory)
    except OSError as e:
        raise CaseError(f"{case.path}: cannot write results to {directory!r} ({e.strerror})") from None
    return written


def _dataset_shapes(results):
    """{HDF5 dataset path: shape} of the nodal fields and cells that write_hdf5 writes."""
    f, cells = results["fields"], results.get("cells")
    shapes = {"/nodes/coordinates": f.shape("coordinates"),
              **{f"/fields/{name}": f.shape(name) for name in ("displacement", "stress", "von_mises")}}
    if cells is not None:
        shapes.update({f"/cells/{name}": cells.shape(name) for name in ("centres", "pressure")})
    return shapes


def _write_vtk_files(case, results, directory):
    """The .vtu files (and for axisymmetry the mirrors and the .pvd); per load step too.
    Cells: 2D the Delaunay triangles, 3D io.vtk_cells.body_cells (hexahedra or tetrahedra)."""
    coords = results["fields"]["coordinates"]
    cells = vtk_cells.body_cells(case, coords) if coords.shape[1] == 3 else vtk.triangulate(coords)  # once
    axisymmetric = case.model == "axisymmetric"
    series = [(0.0, "", results)]
    if results.get("steps"):
        series = [(s["t"], f"_step{s['step']:03d}", dict(results, fields=s["fields"])) for s in results["steps"]]
        series.append((None, "", results))  # <name>.vtu: the last step
    written, entries = [], []
    for t, tag, res in series:
        path = os.path.join(directory, f"{case.name}{tag}.vtu")
        _atomic(path, lambda p: write_vtk(p, res, cells))
        written.append(path)
        parts = [os.path.basename(path)]
        if axisymmetric:
            mirror = os.path.join(directory, f"{case.name}{tag}_mirror.vtu")
            _atomic(mirror, lambda p: write_vtk(p, res, cells, mirror=True))
            written.append(mirror)
            parts.append(os.path.basename(mirror))
        if t is not None:
            entries += [(t, i, name) for i, name in enumerate(parts)]
    if axisymmetric or results.get("steps"):
        pvd = os.path.join(directory, f"{case.name}.pvd")
        _atomic(pvd, lambda p: write_pvd(p, entries))
        written.append(pvd)
    if case.output.mirror:
        full = os.path.join(directory, f"{case.name}_full.vtu")
        _atomic(full, lambda p: write_reflected_vtk(p, case, results, cells))
        written.append(full)
    return written


def reflections(case, fields, names):
    """The model's point fields reflected across every combination of the symmetry
    planes [output] mirror: [(coordinates, displacement, stress)], the model first.
    A reflection across a plane normal to axis a negates x_a - plane, u_a and every
    stress component with exactly one index a (names: Voigt names, e.g. 'xz')."""
    parts = [(fields["coordinates"], fields["displacement"], fields["stress"])]
    for side in case.output.mirror:
        axis, value = case.geometry.side_coordinate(side)
        letter = "xyz"[axis]
        flip = np.array([-1.0 if n.count(letter) == 1 else 1.0 for n in names])
        sign = np.ones(case.geometry.dim)
        sign[axis] = -1.0
        for x, u, s in list(parts):
            y = x.copy()
            y[:, axis] = 2.0 * value - y[:, axis]
            parts.append((y, u * sign, s * flip))
    return parts


def write_reflected_vtk(path, case, results, cells):
    """The whole body of a symmetric model (reflections) in one .vtu: each copy with
    the model's cells (ncells, 4 or 8), reordered in the copies reflected an odd number
    of times so that they stay positively oriented, the point fields, and `part`
    (0 = the model)."""
    f = results["fields"]
    parts = reflections(case, f, results["stress_components"])
    n = len(f["coordinates"])
    # copy k is reflected across the planes of the set bits of k (see reflections)
    cells = np.concatenate([(vtk_cells.reflected(cells) if bin(k).count("1") % 2 else cells) + k * n
                            for k in range(len(parts))])
    data = {"displacement": np.concatenate([p[1] for p in parts]), "stress": np.concatenate([p[2] for p in parts]),
            "von_mises": np.tile(f["von_mises"], len(parts)),
            "part": np.repeat(np.arange(len(parts), dtype=np.int64), n)}
    vtk.write_vtu(path, np.concatenate([p[0] for p in parts]), data, cells=cells,
                  components={"stress": results["stress_components"]})


def write_pvd(path, entries):
    """ParaView collection of (timestep, part, file) entries (names relative to the .pvd)."""
    parts = "".join(f'    <DataSet timestep="{t:.6g}" part="{i}" file="{name}"/>\n' for t, i, name in entries)
    with open(path, "w") as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                f"{parts}  </Collection>\n</VTKFile>\n")


def write_vtk(path, results, cells, mirror=False):
    """Point fields on the `cells` of the nodes (2D: triangles (ntri, 3); 3D: see
    _write_vtk_files); mirror=True (axisymmetric) reflects x (= r) and u_x (the
    triangles stay valid: reflection keeps them)."""
    f = results["fields"]
    coords, disp, stress = f["coordinates"], f["displacement"], f["stress"]
    if mirror:
        coords = coords * np.array([-1.0, 1.0])
        disp = disp * np.array([-1.0, 1.0])
        stress = stress.copy()
        stress[:, -1] *= -1.0  # the shear sigma_rz changes sign under r -> -r
    data = {"displacement": disp, "stress": stress, "von_mises": f["von_mises"]}
    for name, ids in results["sets"].items():
        member = np.zeros(len(f["coordinates"]), dtype=np.uint8)
        member[ids] = 1
        data[f"set_{name}"] = member
    vtk.write_vtu(path, coords, data, cells=cells, components={"stress": results["stress_components"]})


def write_hdf5(path, case, results):
    import h5py

    f = results["fields"]
    with h5py.File(path, "w") as h5:
        nodes = h5.create_group("nodes")
        _streamed(nodes, "coordinates", f)
        sets = nodes.create_group("sets")
        for name, ids in results["sets"].items():
            sets.create_dataset(name, data=np.asarray(ids, dtype=np.int64))
        fields = h5.create_group("fields")
        _streamed(fields, "displacement", f)
        st = _streamed(fields, "stress", f)
        st.attrs["components"] = np.array(results["stress_components"], dtype="S")
        st.attrs["order"] = "Voigt: " + ", ".join(results["stress_components"])
        _streamed(fields, "von_mises", f)
        if results.get("cells") is not None:  # projected formulation: the pressure of each background cell
            cg = h5.create_group("cells")
            _streamed(cg, "centres", results["cells"])
            _streamed(cg, "pressure", results["cells"])
        res = h5.create_group("results")
        a = res.attrs
        a["case"] = case.name
        a["case_file"] = os.path.abspath(case.path)
        a["model"] = case.model
        a["formulation"] = case.formulation.type
        a["E"] = case.material.E
        a["nu"] = case.material.nu
        for key in ("n_nodes", "n_dofs", "n_ranks", "n_quadrature_points", "nonzeros", "iterations"):
            a[key] = int(results[key])
        a["residual_norm"] = float(results["residual_norm"])
        for key in ("converged_reason", "ksp_type", "pc_type"):
            a[key] = str(results[key])
        for name, vec in results["reactions"].items():
            a[f"reaction_{name}"] = np.asarray(vec, dtype=float)
        if "reactions_full" in results:  # a symmetric part: reaction_full_<set> = symmetry_factor x reaction_<set>
            a["symmetry_factor"] = float(results["symmetry_factor"])
            for name, vec in results["reactions_full"].items():
                a[f"reaction_full_{name}"] = np.asarray(vec, dtype=float)
        for name, seconds in results["timings"].items():
            a[f"time_{name}"] = float(seconds)
        for key in ("error_displacement", "error_stress"):
            if key in results:
                a[key] = float(results[key])
        if results.get("steps"):
            _write_steps(h5, case, results)
        if "probes" in results:
            res.create_dataset("probes", data=results["probes"])
            res.create_dataset("probe_displacement", data=results["probe_displacement"])


def _streamed(group, name, source):
    """Dataset `name` of `group` filled range by range from `source` (a
    nodal_fields.RankZeroView: .shape, .dtype, .fill(name, target)); returns it."""
    dataset = group.create_dataset(name, shape=source.shape(name), dtype=source.dtype(name))
    source.fill(name, dataset)
    return dataset


def _write_steps(h5, case, results):
    """/steps of a finite-strain run: load_factor (n,), displacement (n,) the applied
    prescribed displacement (the largest prescribed value times t), reaction_<set> (n, dim),
    newton_iterations (n,), inverted_nodes (n,) (nodes whose nodal F has det F <= 0:
    their stress is from the nearest integration units' F); /results attrs law,
    newton_iterations."""
    steps = results["steps"]
    g = h5.create_group("steps")
    t = np.array([s["t"] for s in steps])
    g.create_dataset("load_factor", data=t)
    values = [v for bc in case.displacements for _, v in bc.components]
    largest = max(values, key=abs) if values else 0.0
    g.create_dataset("displacement", data=t * largest)
    for name in steps[-1]["reactions"]:
        g.create_dataset(f"reaction_{name}", data=np.array([s["reactions"][name] for s in steps]))
    g.create_dataset("newton_iterations", data=np.array([s["newton_iterations"] for s in steps], dtype=np.int64))
    g.create_dataset("inverted_nodes", data=np.array([s["inverted_nodes"] for s in steps], dtype=np.int64))
    if "contact" in steps[-1]:  # contact: active nodes, total radial / axial force on them (N), penetration (mm)
        for key, kind in (("active", np.int64), ("radial_force", float), ("axial_force", float),
                          ("penetration", float)):
            g.create_dataset(f"contact_{key}", data=np.array([s["contact"][key] for s in steps], dtype=kind))
    h5["results"].attrs["law"] = results["law"]
    h5["results"].attrs["complete"] = not results.get("incomplete")  # false: a step failed, the converged ones kept
    if results.get("incomplete"):
        h5["results"].attrs["incomplete"] = results["incomplete"]
    h5["results"].attrs["newton_iterations"] = int(results["newton_iterations"])
