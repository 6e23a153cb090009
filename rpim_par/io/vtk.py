"""VTK XML UnstructuredGrid (.vtu) writer, numpy only (no VTK dependency at run time).

2D points get z = 0 and vectors three components, so a deformed shape in ParaView is
one "Warp By Vector" (displacement) away.  Cells are the Delaunay triangles (3D:
tetrahedra, so that ParaView shows a body with its surface and clips) of the nodes
(for colouring; the solver itself uses no mesh), or plain vertices.
"""

import base64

import numpy as np
from scipy.spatial import Delaunay

VTK_VERTEX, VTK_TRIANGLE, VTK_TETRA = 1, 5, 10
_TYPES = {np.dtype("float64"): "Float64", np.dtype("int64"): "Int64", np.dtype("uint8"): "UInt8",
          np.dtype("float32"): "Float32", np.dtype("int32"): "Int32"}


def triangulate(points):
    """Delaunay simplices of the points: triangles (ntri, 3) in 2D, tetrahedra
    (ntet, 4) in 3D (slivers of flat 3D faces included: they are only drawn)."""
    return Delaunay(points).simplices.astype(np.int64)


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
    "delaunay", "vertex", or given simplices (triangles (ntri, 3) or tetrahedra (ntet, 4)).
    components: {name: component names} for multi-component arrays."""
    components = components or {}
    n = len(points)
    if isinstance(cells, str) and cells == "delaunay" and n > points.shape[1]:
        cells = triangulate(points)
    if isinstance(cells, np.ndarray):  # given simplices
        conn = cells
        per = conn.shape[1]
        ctype = VTK_TRIANGLE if per == 3 else VTK_TETRA
    else:
        conn = np.arange(n, dtype=np.int64)[:, None]
        ctype, per = VTK_VERTEX, 1
    ncells = len(conn)
    parts = [
        '<?xml version="1.0"?>\n',
        '<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
        "<UnstructuredGrid>\n",
        f'<Piece NumberOfPoints="{n}" NumberOfCells="{ncells}">\n',
        '<PointData Vectors="displacement">\n',
    ]
    for name, data in point_data.items():
        data = np.asarray(data)
        if data.dtype == bool:
            data = data.astype(np.uint8)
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
