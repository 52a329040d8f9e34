#!/usr/bin/env python3
"""Reference values of geology-vti/channels.vti (cell data) from VTK, for tests/real_data.rs."""
import os
import numpy as np
import vtk
from vtk.util import numpy_support as ns
D = os.environ.get('VOXCAST_DATA', os.path.expanduser('~/.cache/voxcast/data'))
r = vtk.vtkXMLImageDataReader(); r.SetFileName(f'{D}/geology-vti/channels.vti'); r.Update()
im = r.GetOutput()
a = ns.vtk_to_numpy(im.GetCellData().GetArray('facies'))
print(a.dtype, a.shape, a.min(), a.max(), repr(a.astype(np.float64).mean()))
nx, ny, nz = [d - 1 for d in im.GetDimensions()]
for p in [(0, 0, 0), (nx - 1, ny - 1, nz - 1), (nx // 2, ny // 2, nz // 2), (nx // 3, (2 * ny) // 3, nz // 4), (nx - 1, 0, nz // 2), (17, 201, 63)]:
    print(p, a[p[0] + nx * (p[1] + ny * p[2])])
