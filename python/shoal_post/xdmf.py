"""Check that XDMF (.xmf) files agree with the HDF5 datasets they reference
(`shoal-post check-xdmf FILE.xmf [FILE.xmf ...]`).

For every uniform grid in each file this checks that
  * every DataItem with Format="HDF" names an existing dataset (file path relative to the .xmf),
    whose shape equals the declared Dimensions and whose dtype matches NumberType/Precision;
  * a Polyvertex topology's NumberOfElements equals the first dimension of the XYZ geometry,
    and node-centred attributes have that many rows;
  * a 3DCoRectMesh topology's Dimensions equal the cell counts + 1 of cell-centred attributes
    (or the point counts of node-centred ones), and its ORIGIN_DXDYDZ geometry holds 2 x 3 values;
  * Scalar/Vector/Tensor attributes have 1/3/9 components.

Prints one line per problem and a final "xdmf check: N files, M datasets, K problems" line.
Exit status: 0 without problems, 1 with problems, 2 on a usage error.
ParaView silently shows nothing (or crashes) on such mismatches, hence a separate checker.
"""

import os
import xml.etree.ElementTree as ET

import h5py
import numpy as np

# XDMF NumberType -> (numpy dtype kind, default Precision in bytes).
NUMBER_TYPES = {
    "FLOAT": ("f", 4),
    "INT": ("i", 4),
    "UINT": ("u", 4),
    "CHAR": ("i", 1),
    "UCHAR": ("u", 1),
}

# Trailing component count required by each AttributeType; None means any.
ATTRIBUTE_COMPONENTS = {"SCALAR": 1, "VECTOR": 3, "TENSOR": 9, "TENSOR6": 6, "MATRIX": None}


def upper_attribute(element, *names, default=""):
    """First present attribute among names (XDMF accepts aliases such as Type/TopologyType)."""
    for name in names:
        if name in element.attrib:
            return element.attrib[name].strip().upper()
    return default.upper()


def parse_dimensions(text):
    try:
        dims = tuple(int(token) for token in text.split())
    except ValueError:
        return None
    return dims if dims and all(d >= 0 for d in dims) else None


class Checker:
    def __init__(self):
        self.files = 0
        self.datasets = 0
        self.problems = 0
        self._open_h5 = {}

    def problem(self, where, message):
        self.problems += 1
        print("%s: %s" % (where, message))

    def close(self):
        for handle in self._open_h5.values():
            if handle is not None:
                handle.close()
        self._open_h5.clear()

    def _h5_file(self, where, path):
        """Opened once per path; None if it cannot be opened, reported at the first reference
        only, since every later DataItem pointing into the same file would repeat it."""
        if path not in self._open_h5:
            try:
                self._open_h5[path] = h5py.File(path, "r")
            except (OSError, ValueError) as error:
                self._open_h5[path] = None
                self.problem(where, "cannot open HDF5 file %s: %s" % (path, error))
        return self._open_h5[path]

    # -- DataItems -------------------------------------------------------------------------------

    def check_data_item(self, where, item, xmf_dir):
        """Checks one DataItem; returns its declared dimensions (or None if unusable)."""
        dims = parse_dimensions(item.get("Dimensions", ""))
        if dims is None:
            self.problem(where, "DataItem has invalid Dimensions %r" % item.get("Dimensions"))
            return None
        data_format = upper_attribute(item, "Format", default="XML")
        if data_format == "HDF":
            self.check_hdf_item(where, item, dims, xmf_dir)
        elif data_format == "XML":
            values = (item.text or "").split()
            expected = int(np.prod(dims))
            if len(values) != expected:
                self.problem(
                    where,
                    "XML DataItem holds %d values, Dimensions %s need %d"
                    % (len(values), " ".join(map(str, dims)), expected),
                )
        return dims

    def check_hdf_item(self, where, item, dims, xmf_dir):
        self.datasets += 1
        reference = (item.text or "").strip()
        # "file.h5:/dataset"; the dataset path starts with '/', which separates it from a ':'
        # that may occur inside the file name.
        split = reference.find(":/")
        if split <= 0:
            self.problem(where, "HDF DataItem %r is not of the form FILE:/DATASET" % reference)
            return
        file_name, dataset_path = reference[:split], reference[split + 1 :]
        h5_path = os.path.normpath(os.path.join(xmf_dir, file_name))
        where = "%s: %s" % (where, reference)
        h5 = self._h5_file(where, h5_path)
        if h5 is None:
            return
        dataset = h5.get(dataset_path)
        if dataset is None or not isinstance(dataset, h5py.Dataset):
            self.problem(where, "no dataset %s in %s" % (dataset_path, h5_path))
            return
        if tuple(dataset.shape) != dims:
            self.problem(
                where,
                "declared Dimensions %s but dataset shape is %s"
                % (" ".join(map(str, dims)), " ".join(map(str, dataset.shape)) or "scalar"),
            )
        number_type = upper_attribute(item, "NumberType", "DataType", default="Float")
        if number_type not in NUMBER_TYPES:
            self.problem(where, "unknown NumberType %r" % number_type)
            return
        kind, default_precision = NUMBER_TYPES[number_type]
        try:
            precision = int(item.get("Precision", default_precision))
        except ValueError:
            self.problem(where, "invalid Precision %r" % item.get("Precision"))
            return
        if dataset.dtype.kind != kind or dataset.dtype.itemsize != precision:
            self.problem(
                where,
                "declared NumberType=%s Precision=%d but dataset dtype is %s"
                % (number_type.capitalize(), precision, dataset.dtype),
            )

    def first_data_item_dims(self, where, parent, xmf_dir):
        items = parent.findall("DataItem")
        all_dims = [self.check_data_item(where, item, xmf_dir) for item in items]
        return all_dims[0] if all_dims else None

    # -- Grids -----------------------------------------------------------------------------------

    def check_uniform_grid(self, where, grid, xmf_dir):
        topology = grid.find("Topology")
        geometry = grid.find("Geometry")
        if topology is None or geometry is None:
            self.problem(where, "uniform grid without Topology or Geometry")
            return
        for time in grid.findall("Time"):
            try:
                float(time.get("Value", ""))
            except ValueError:
                self.problem(where, "Time Value %r is not a number" % time.get("Value"))

        topology_type = upper_attribute(topology, "TopologyType", "Type")
        geometry_type = upper_attribute(geometry, "GeometryType", "Type", default="XYZ")
        for item in topology.findall("DataItem"):
            self.check_data_item(where + " Topology", item, xmf_dir)
        geometry_items = geometry.findall("DataItem")
        geometry_dims = [
            self.check_data_item(where + " Geometry", item, xmf_dir) for item in geometry_items
        ]

        point_count = None  # rows a node-centred attribute must have (Polyvertex)
        points_zyx = None  # (nz+1, ny+1, nx+1) for 3DCoRectMesh
        if topology_type == "POLYVERTEX":
            elements = topology.get("NumberOfElements")
            if geometry_type != "XYZ" or not geometry_dims or geometry_dims[0] is None:
                self.problem(where, "Polyvertex grid needs an XYZ geometry DataItem")
            elif len(geometry_dims[0]) != 2 or geometry_dims[0][1] != 3:
                self.problem(where, "XYZ geometry Dimensions must be 'n 3', got %s"
                             % " ".join(map(str, geometry_dims[0])))
            else:
                point_count = geometry_dims[0][0]
                if elements is None or not elements.strip().isdigit():
                    self.problem(where, "Polyvertex NumberOfElements %r is not a count" % elements)
                elif int(elements) != point_count:
                    self.problem(where, "Polyvertex NumberOfElements=%s but geometry has %d points"
                                 % (elements, point_count))
        elif topology_type == "3DCORECTMESH":
            points_zyx = parse_dimensions(topology.get("Dimensions", ""))
            if points_zyx is None or len(points_zyx) != 3:
                self.problem(where, "3DCoRectMesh needs 3 Dimensions, got %r"
                             % topology.get("Dimensions"))
                points_zyx = None
            if geometry_type != "ORIGIN_DXDYDZ":
                self.problem(where, "3DCoRectMesh expects ORIGIN_DXDYDZ geometry, got %s"
                             % geometry_type)
            elif len(geometry_dims) != 2 or any(d != (3,) for d in geometry_dims):
                self.problem(where, "ORIGIN_DXDYDZ geometry needs two DataItems of Dimensions 3")

        for attribute in grid.findall("Attribute"):
            self.check_attribute(where, attribute, xmf_dir, point_count, points_zyx)

    def check_attribute(self, where, attribute, xmf_dir, point_count, points_zyx):
        name = attribute.get("Name", "?")
        where = "%s Attribute '%s'" % (where, name)
        dims = self.first_data_item_dims(where, attribute, xmf_dir)
        if dims is None:
            if attribute.find("DataItem") is None:
                self.problem(where, "attribute without DataItem")
            return
        center = upper_attribute(attribute, "Center", default="Node")
        attribute_type = upper_attribute(attribute, "AttributeType", "Type", default="Scalar")
        item_rank = 1
        if point_count is not None and center == "NODE" and dims[0] != point_count:
            self.problem(
                where, "has %d rows, the Polyvertex grid has %d points" % (dims[0], point_count)
            )
        if points_zyx is not None:
            item_rank = 3
            expected = points_zyx if center == "NODE" else tuple(p - 1 for p in points_zyx)
            if center not in ("NODE", "CELL"):
                self.problem(where, "unsupported Center %s on a 3DCoRectMesh" % center)
            elif tuple(dims[:3]) != expected:
                self.problem(
                    where,
                    "%s-centred Dimensions %s do not match topology Dimensions %s (%s)"
                    % (center.capitalize(), " ".join(map(str, dims)),
                       " ".join(map(str, points_zyx)),
                       "points = cells + 1" if center == "CELL" else "points"),
                )
        if attribute_type not in ATTRIBUTE_COMPONENTS:
            self.problem(where, "unknown AttributeType %s" % attribute_type)
            return
        components = ATTRIBUTE_COMPONENTS[attribute_type]
        actual = 1 if len(dims) == item_rank else dims[-1]
        if len(dims) > item_rank + 1:
            self.problem(where, "Dimensions %s have too many axes" % " ".join(map(str, dims)))
        elif components is not None and actual != components:
            self.problem(where, "AttributeType %s needs %d components, Dimensions give %d"
                         % (attribute_type.capitalize(), components, actual))

    def walk_grids(self, where, grid, xmf_dir):
        grid_type = upper_attribute(grid, "GridType", default="Uniform")
        name = grid.get("Name")
        label = "%s grid '%s'" % (where, name) if name else "%s grid" % where
        if grid_type == "UNIFORM":
            self.check_uniform_grid(label, grid, xmf_dir)
        elif grid_type in ("COLLECTION", "TREE"):
            for child in grid.findall("Grid"):
                self.walk_grids(where, child, xmf_dir)
        else:
            self.problem(label, "unsupported GridType %s (not checked)" % grid_type)

    def check_file(self, xmf_path):
        self.files += 1
        self.close()  # a missing HDF5 file is then reported once per .xmf, not once per run
        try:
            root = ET.parse(xmf_path).getroot()
        except (OSError, ET.ParseError) as error:
            self.problem(xmf_path, "cannot parse: %s" % error)
            return
        if root.tag != "Xdmf":
            self.problem(xmf_path, "root element is <%s>, expected <Xdmf>" % root.tag)
            return
        domains = root.findall("Domain")
        if not domains:
            self.problem(xmf_path, "no <Domain>")
        xmf_dir = os.path.dirname(os.path.abspath(xmf_path))
        for domain in domains:
            for grid in domain.findall("Grid"):
                self.walk_grids(xmf_path, grid, xmf_dir)


def check_files(paths):
    """Checks every .xmf of paths; returns the Checker (files, datasets, problems)."""
    checker = Checker()
    try:
        for xmf_path in paths:
            checker.check_file(xmf_path)
    finally:
        checker.close()
    return checker


def add_arguments(parser):
    parser.add_argument("files", nargs="+", metavar="FILE.xmf")


def main(args):
    checker = check_files(args.files)
    print("xdmf check: %d files, %d datasets, %d problems"
          % (checker.files, checker.datasets, checker.problems))
    return 0 if checker.problems == 0 else 1
