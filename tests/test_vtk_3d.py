"""3D VTK output (io.vtk through pyvista, cells of io.vtk_cells): octree and grid nodes
are drawn as hexahedra, the mirrored full body as reflected hexahedra, other node sets
as Delaunay tetrahedra; every cell positively oriented and the cells filling the box.
2D output does not import pyvista."""

import os
import sys

import numpy as np
import pytest

from helpers import read_results, run_in_process, variant, write_case

VTK_TETRA, VTK_HEXAHEDRON = 10, 12
VOLUME = 2.0 * 1.0 * 1.5  # the box of CASE

# a linear field (the patch test) on a small box: cheap, and any node set solves it
CASE = {
    "name": "body",
    "model": "solid",
    "geometry": {"type": "box", "x": [0.0, 2.0], "y": [0.0, 1.0], "z": [0.0, 1.5]},
    "nodes": {"generator": "grid", "n": [5, 3, 4]},
    "material": {"E": 1000.0, "nu": 0.3},
    "rpim": {"support": "nearest", "n_support": 20},
    "quadrature": {"cells": [2, 1, 2], "scheme": "consistent_gauss", "order": 2, "subcells": 1},
    "sets": {"left": {"side": "left"}},
    "exact": {"type": "linear", "ux": [0.1, 0.01, 0.02, -0.03], "uy": [-0.2, 0.015, -0.01, 0.005],
              "uz": [0.05, -0.02, 0.03, 0.01]},
    "displacement": [{"set": "left", "exact": True}],
    "traction": [{"side": s, "exact": True} for s in ("right", "front", "back", "bottom", "top")],
    "solver": {"ksp_type": "preonly", "pc_type": "lu"},  # direct: the test is about the output
    "output": {"vtk": True, "hdf5": True, "mirror": ["left", "front"]},
}
OCTREE = {"generator": "octree", "h0": 0.3, "slope": 0.5, "focus": [[0.0, 0.0, 1.5]]}
# graded nodes need cells graded with them: on the 2 x 1 x 2 cells the octree's 32 Gauss
# points left the stiffness singular (LU failed) once the supports' ties changed
OCTREE_CELLS = dict(CASE["quadrature"], refine_to=1.0)


def _run(tmp_path, nodes):
    """(body.vtu, body_full.vtu, HDF5 displacement) of CASE on `nodes`, read with pyvista."""
    import pyvista as pv

    out = tmp_path / "out"
    quadrature = OCTREE_CELLS if nodes["generator"] == "octree" else CASE["quadrature"]
    run_in_process(write_case(tmp_path, variant(CASE, nodes=nodes, quadrature=quadrature)), out)
    assert not any(".tmp" in name for name in os.listdir(out))
    u, _ = read_results(out / "body.h5")
    return pv.read(str(out / "body.vtu")), pv.read(str(out / "body_full.vtu")), u


def _volumes(mesh):
    return mesh.compute_cell_sizes(length=False, area=False)["Volume"]


@pytest.mark.parametrize("nodes", [{"generator": "grid", "n": [5, 3, 4]}, OCTREE], ids=["grid", "octree"])
def test_grid_and_octree_nodes_are_drawn_as_hexahedra(tmp_path, nodes):
    mesh, full, u = _run(tmp_path, nodes)
    print("hexahedra", nodes["generator"], mesh.n_points, mesh.n_cells)
    assert set(mesh.celltypes) == {VTK_HEXAHEDRON}
    assert mesh.n_points == len(u)
    if nodes["generator"] == "grid":
        assert mesh.n_cells == 4 * 2 * 3
    else:
        assert len(np.unique(np.round(_volumes(mesh), 12))) > 1  # graded: leaves of several sizes
    assert np.array_equal(mesh.point_data["displacement"], u)
    # the arrays of the writer before pyvista, with their component names
    assert set(mesh.point_data.keys()) == {"displacement", "stress", "von_mises", "set_left"}
    stress = mesh.GetPointData().GetArray("stress")
    assert [stress.GetComponentName(i) for i in range(6)] == ["xx", "yy", "zz", "yz", "xz", "xy"]
    assert mesh.point_data.active_vectors_name == "displacement"
    v = _volumes(mesh)
    assert v.min() > 0 and abs(v.sum() - VOLUME) < 1e-9 * VOLUME
    # the full body from the quarter (planes x = 0, y = 0): 4 reflected copies, all positive
    assert set(full.celltypes) == {VTK_HEXAHEDRON} and full.n_points == 4 * len(u)
    w = _volumes(full)
    assert w.min() > 0 and abs(w.sum() - 4.0 * v.sum()) < 1e-9 * w.sum()
    assert np.array_equal(np.bincount(full.point_data["part"]), [len(u)] * 4)
    assert np.allclose(full.bounds, [-2.0, 2.0, -1.0, 1.0, 0.0, 1.5])


def test_jittered_nodes_are_drawn_as_positive_tetrahedra(tmp_path):
    mesh, full, u = _run(tmp_path, {"generator": "jittered", "n": [5, 3, 4], "jitter": 0.25, "seed": 3})
    assert set(mesh.celltypes) == {VTK_TETRA} and mesh.n_points == len(u)
    assert np.array_equal(mesh.point_data["displacement"], u)
    v, w = _volumes(mesh), _volumes(full)
    assert v.min() >= 0 and abs(v.sum() - VOLUME) < 1e-9 * VOLUME  # boundary nodes stay on the box
    assert w.min() >= 0 and abs(w.sum() - 4.0 * VOLUME) < 1e-9 * VOLUME


def test_2d_output_does_not_import_pyvista(tmp_path, monkeypatch):
    from rpim_par.io import vtk

    monkeypatch.setitem(sys.modules, "pyvista", None)  # `import pyvista` now fails
    points = np.random.default_rng(0).random((20, 2))
    vtk.write_vtu(str(tmp_path / "a.vtu"), points, {"displacement": np.zeros((20, 2))})
    with pytest.raises(ImportError):
        vtk.write_vtu(str(tmp_path / "b.vtu"), np.column_stack([points, points[:, 0]]), {}, cells="vertex")
