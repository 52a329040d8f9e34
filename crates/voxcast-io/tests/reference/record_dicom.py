#!/usr/bin/env python3
"""Reference values of the DICOM data sets (SimpleITK series reader, pydicom + pylibjpeg) for tests/real_data.rs."""
import json, sys, os, numpy as np, SimpleITK as sitk, pydicom
D=os.environ.get('VOXCAST_DATA', os.path.expanduser('~/.cache/voxcast/data'))
out={}
def pts(shape):
    nx,ny,nz=shape
    return [(0,0,0),(nx-1,ny-1,nz-1),(nx//2,ny//2,nz//2),(nx//3,(2*ny)//3,nz//4),(nx-1,0,nz//2)]
r=sitk.ImageSeriesReader()
d=f'{D}/ct-chest/example_ct_dicom'
names=r.GetGDCMSeriesFileNames(d)
r.SetFileNames(names)
im=r.Execute()
a=sitk.GetArrayFromImage(im)  # z,y,x
sh=im.GetSize()
A=np.array(im.GetDirection()).reshape(3,3)@np.diag(im.GetSpacing())
aff=np.eye(4); aff[:3,:3]=A; aff[:3,3]=im.GetOrigin()
out['ct-dicom']=dict(dims=list(sh), dtype=str(a.dtype), affine_lps=aff.tolist(), first_file=os.path.basename(names[0]),
   values=[[list(p), float(a[p[2],p[1],p[0]])] for p in pts(sh)], min=float(a.min()), max=float(a.max()), mean=float(a.astype(np.float64).mean()))
for f in ['CT_small.dcm','MR_small.dcm','MR_small_RLE.dcm','MR_small_jp2klossless.dcm','MR_small_bigendian.dcm','emri_small.dcm','emri_small_RLE.dcm','emri_small_big_endian.dcm','emri_small_jpeg_2k_lossless.dcm']:
    ds=pydicom.dcmread(f'{D}/dicom-small/{f}')
    a=ds.pixel_array.astype(np.float64)
    if a.ndim==2: a=a[None]
    a=a*float(ds.get('RescaleSlope',1))+float(ds.get('RescaleIntercept',0))
    sh=(a.shape[2],a.shape[1],a.shape[0])
    out[f]=dict(dims=list(sh), values=[[list(p), float(a[p[2],p[1],p[0]])] for p in pts(sh)], min=float(a.min()), max=float(a.max()), mean=float(a.mean()))
json.dump(out, sys.stdout, indent=1)
