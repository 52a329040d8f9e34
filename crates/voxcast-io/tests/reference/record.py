#!/usr/bin/env python3
"""Records the reference values in tests/real_data.rs from independent readers.

    python3 -m venv /tmp/ref && /tmp/ref/bin/pip install numpy nibabel pynrrd mrcfile vtk pydicom SimpleITK pylibjpeg pylibjpeg-openjpeg
    VOXCAST_DATA=... /tmp/ref/bin/python record.py
"""
import json, sys, numpy as np, nibabel as nib, nrrd, mrcfile
import os
D=os.environ.get('VOXCAST_DATA', os.path.expanduser('~/.cache/voxcast/data'))
out={}
def pts(shape):
    nx,ny,nz=shape
    return [(0,0,0),(nx-1,ny-1,nz-1),(nx//2,ny//2,nz//2),(nx//3,(2*ny)//3,nz//4),(nx-1,0,nz//2)]
for name,rel in [('ct-chest','ct-chest/example_ct.nii.gz'),('mri-head','mri-head/ch2.nii.gz'),('t1-small','t1-small/KmeansTest_T1UCharRaw.nii.gz')]:
    img=nib.load(f'{D}/{rel}')
    a=np.asanyarray(img.dataobj)  # scaled as nibabel applies scl_slope/inter
    L=np.diag([-1,-1,1,1.0]) @ img.affine
    sh=a.shape[:3]
    out[name]=dict(file=rel, dims=list(sh), dtype=str(img.get_data_dtype()), loaded_dtype=str(a.dtype), zooms=[float(z) for z in img.header.get_zooms()[:3]],
      affine_lps=L.tolist(), sform=int(img.header['sform_code']), qform=int(img.header['qform_code']), slope=float(img.header['scl_slope']) if np.isfinite(img.header['scl_slope']) else None, inter=float(img.header['scl_inter']) if np.isfinite(img.header['scl_inter']) else None,
      codes=''.join(nib.aff2axcodes(img.affine)),
      values=[[list(p), float(a[p])] for p in pts(sh)], min=float(a.min()), max=float(a.max()), mean=float(a.astype(np.float64).mean()))
for rel in ['mr-nrrd/brain1_image.nrrd','mr-nrrd/breast1_image.nrrd']:
    d,h=nrrd.read(f'{D}/{rel}')
    out[rel]=dict(file=rel, dims=list(d.shape), dtype=str(d.dtype), header={k:(v.tolist() if hasattr(v,'tolist') else v) for k,v in h.items() if k in ('space','space directions','space origin','type','encoding','sizes','kinds')},
      values=[[list(p), float(d[p])] for p in pts(d.shape)], min=float(d.min()), max=float(d.max()), mean=float(d.astype(np.float64).mean()))
with mrcfile.open(f'{D}/cryo-em/EMD-3197.map', permissive=True) as m:
    a=m.data  # [section,row,col]
    h=m.header
    out['cryo-em']=dict(shape_zyx=list(a.shape), dtype=str(a.dtype), voxel=[float(m.voxel_size.x),float(m.voxel_size.y),float(m.voxel_size.z)],
      mapcrs=[int(h.mapc),int(h.mapr),int(h.maps)], start=[int(h.nxstart),int(h.nystart),int(h.nzstart)], origin=[float(h.origin.x),float(h.origin.y),float(h.origin.z)],
      nsymbt=int(h.nsymbt), values=[[ [p[2],p[1],p[0]], float(a[p])] for p in [(0,0,0),(a.shape[0]//2,a.shape[1]//2,a.shape[2]//2),(a.shape[0]-1,a.shape[1]-1,a.shape[2]-1),(3,7,11)]],
      min=float(a.min()), max=float(a.max()), mean=float(a.astype(np.float64).mean()))
json.dump(out, sys.stdout, indent=1)
