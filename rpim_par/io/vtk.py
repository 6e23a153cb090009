"""VTK XML UnstructuredGrid (.vtu) writer: 2D by hand (numpy only), 3D through pyvista.

2D points get z = 0 and vectors three components, so a deformed shape in ParaView is
one "Warp By Vector" (displacement) away.  Cells (for colouring; the solver itself
uses no mesh) are given (2D: triangles; 3D: tetrahedra or hexahedra, io.vtk_cells,
so that ParaView shows a body with its surface and clips), the Delaunay simplices of
the nodes, or plain vertices.  pyvista is imported only when a 3D file is written:
its import costs ~0.5 s per process, as much as a quarter of a whole 2D run.
"""

import base64

import numpy as np

from ..core.spatial import delaunay_simplices

VTK_VERTEX, VTK_TRIANGLE, VTK_TETRA, VTK_HEXAHEDRON = 1, 5, 10, 12
_CELL_TYPES = {3: VTK_TRIANGLE, 4: VTK_TETRA, 8: VTK_HEXAHEDRON}  # by corners per cell
_TYPES = {np.dtype("float64"): "Float64", np.dtype("int64"): "Int64", np.dtype("uint8"): "UInt8",
          np.dtype("float32"): "Float32", np.dtype("int32"): "Int32"}


def triangulate(points):
    """Delaunay simplices of the points: triangles (ntri, 3) in 2D, tetrahedra
    (ntet, 4) in 3D (slivers of flat 3D faces included: they are only drawn)."""
    return delaunay_simplices(points).astype(np.int64)


def _array(name, data, components=None):
    data = np.ascontiguousarray(data)
    ncomp = 1 if data.ndim == 1 else data.shape[1]
    raw = data.tobytes()
    encoded = base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")
    attrs = f'type="{_TYPES[data.dtype]}" format="binary"'
    if name:
        attrs += f' Name="{name}"'
    if ncomp > 1:
        attrs += f' NumberOfComponents="{ncomp}"'
    for i, c in enumerate(components or ()):
        attrs += f' ComponentName{i}="{c}"'
    return f"<DataArray {attrs}>{encoded}</DataArray>\n"


def as3d(a):
    """(n, 2) -> (n, 3) with a zero last column."""
    a = np.asarray(a, dtype=float)
    return np.column_stack([a, np.zeros(len(a))]) if a.shape[1] == 2 else a


def write_vtu(path, points, point_data, cells="delaunay", components=None):
    """Write points (N, 2 or 3) and point_data {name: (N,) or (N, k)} to `path`; cells:
    "delaunay", "vertex", or given node ids (ncells, 3) triangles, (ncells, 4)
    tetrahedra or (ncells, 8) VTK-ordered hexahedra.  components: {name: component
    names} for multi-component arrays.  Booleans are written as UInt8."""
    components = components or {}
    n = len(points)
    if isinstance(cells, str) and cells == "delaunay" and n > points.shape[1]:
        cells = triangulate(points)
    if isinstance(cells, np.ndarray):  # given cells
        conn, ctype = cells, _CELL_TYPES[cells.shape[1]]
    else:
        conn, ctype = np.arange(n, dtype=np.int64)[:, None], VTK_VERTEX
    point_data = {name: _stored(data) for name, data in point_data.items()}
    write = _write_pyvista if points.shape[1] == 3 else _write_xml
    write(path, points, point_data, conn, ctype, components)


def _stored(data):
    """The array as written: booleans as uint8 (VTK has no boolean arrays)."""
    data = np.asarray(data)
    return data.astype(np.uint8) if data.dtype == bool else data


def _write_xml(path, points, point_data, conn, ctype, components):
    """The 2D file by hand: binary (base64) arrays, z = 0, vectors of 3 components."""
    n, ncells, per = len(points), len(conn), conn.shape[1]
    parts = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
        "<UnstructuredGrid>\n",
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{ncells}">\n',
        '<PointData Vectors="displacement">\n',
    ]
    for name, data in point_data.items():
        if data.ndim == 2 and data.shape[1] == 2:
            data = as3d(data)
        parts.append(_array(name, data, components.get(name)))
    parts.append("</PointData>\n<Points>\n")
    parts.append(_array(None, as3d(points)))
    parts.append("</Points>\n<Cells>\n")
    parts.append(_array("connectivity", conn.ravel().astype(np.int64)))
    parts.append(_array("offsets", (np.arange(1, ncells + 1) * per).astype(np.int64)))
    parts.append(_array("types", np.full(ncells, ctype, dtype=np.uint8)))
    parts.append("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n")
    with open(path, "w") as f:
        f.writelines(parts)


def _write_pyvista(path, points, point_data, conn, ctype, components):
    """The 3D file through pyvista (binary, zlib-compressed; `path` must end in .vtu:
    pyvista picks the writer from the extension).  As the 2D file: displacement the
    active vectors, no active scalars."""
    import pyvista as pv  # here only: see the module docstring

    grid = pv.UnstructuredGrid({ctype: np.asarray(conn, dtype=np.int64)}, np.asarray(points, dtype=float))
    for name, data in point_data.items():
        grid.point_data.set_array(data, name)
        array = grid.GetPointData().GetArray(name)
        for i, c in enumerate(components.get(name, ())):
            array.SetComponentName(i, c)
    if "displacement" in point_data:
        grid.point_data.active_vectors_name = "displacement"
    grid.save(path, binary=True)
