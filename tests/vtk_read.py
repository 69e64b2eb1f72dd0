"""Reading back what the VTK writers wrote, with VTK's own XML readers (the vtk extra)."""

import vtk
from vtkmodules.util import numpy_support as ns


def read_vti(path):
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def cell_array(img, name, shape):
    """A cell array of image data as an (R, R, R) array in the writer's (x, y, z) order."""
    return ns.vtk_to_numpy(img.GetCellData().GetArray(name)).reshape(shape, order="F")
