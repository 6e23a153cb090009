"""<name>.xdmf: an XDMF (version 2) description of the result file's fields, so
that ParaView (and VTK's vtkXdmfReader) reads them from the HDF5 file where they
lie: the nodes as a point cloud (Polyvertex), displacement as a vector (2D padded
to 3 components by the reader, ready for "Warp By Vector"), each stress component
as a scalar stress_<component> (a hyperslab of /fields/stress: no reader agrees on
the Voigt order of a tensor), von_mises; in the projected formulation a second grid
"cells" with the volumetric cells' pressure.  It is written from the datasets'
shapes alone: no field passes through memory, whatever the node count, which is
why this, and not a VTU file, is the ParaView view of a large run."""

import os


def _item(h5name, dataset, shape):
    dims = " ".join(str(int(n)) for n in shape)
    return (f'<DataItem Dimensions="{dims}" NumberType="Float" Precision="8" Format="HDF">'
            f"{h5name}:{dataset}</DataItem>")


def _column(h5name, dataset, shape, k):
    """Column k of the (n, m) dataset as an (n, 1) hyperslab."""
    n = int(shape[0])
    return (f'<DataItem ItemType="HyperSlab" Dimensions="{n} 1">\n'
            f'      <DataItem Dimensions="3 2" Format="XML">0 {k} 1 1 {n} 1</DataItem>\n'
            f"      {_item(h5name, dataset, shape)}\n    </DataItem>")


def _attribute(name, kind, item):
    return f'   <Attribute Name="{name}" AttributeType="{kind}" Center="Node">\n    {item}\n   </Attribute>\n'


def _grid(name, h5name, coordinates, dim, attributes):
    n = int(coordinates[0])
    geometry = "XY" if dim == 2 else "XYZ"
    return (f'  <Grid Name="{name}" GridType="Uniform">\n'
            f'   <Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1"/>\n'
            f'   <Geometry GeometryType="{geometry}">\n    {_item(h5name, coordinates[1], (n, dim))}\n'
            f"   </Geometry>\n{''.join(attributes)}  </Grid>\n")


def write_xdmf(path, h5path, name, shapes, components):
    """Write `path` describing the HDF5 file h5path (referred to by its name, so
    that both move together).  shapes: {dataset path: shape} of /nodes/coordinates,
    /fields/displacement, /fields/stress, /fields/von_mises and, when present,
    /cells/centres and /cells/pressure; components: the stress components' names."""
    h5name = os.path.basename(h5path)
    n, dim = shapes["/nodes/coordinates"]
    stress = shapes["/fields/stress"]
    displacement = _item(h5name, "/fields/displacement", shapes["/fields/displacement"])
    nodal = [_attribute("displacement", "Vector", displacement),
             *(_attribute(f"stress_{c}", "Scalar", _column(h5name, "/fields/stress", stress, k))
               for k, c in enumerate(components)),
             _attribute("von_mises", "Scalar", _item(h5name, "/fields/von_mises", shapes["/fields/von_mises"]))]
    grids = [_grid(name, h5name, (n, "/nodes/coordinates"), dim, nodal)]
    if "/cells/centres" in shapes:
        pressure = _attribute("pressure", "Scalar", _item(h5name, "/cells/pressure", shapes["/cells/pressure"]))
        grids.append(_grid("cells", h5name, (shapes["/cells/centres"][0], "/cells/centres"), dim, [pressure]))
    with open(path, "w") as f:
        f.write('<?xml version="1.0" ?>\n<Xdmf Version="2.0">\n <Domain>\n' + "".join(grids) + " </Domain>\n</Xdmf>\n")
