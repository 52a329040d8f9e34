name: voxcast
display_name: voxcast
contributions:
  commands:
    - id: voxcast.get_reader
      title: Open a volume with voxcast
      python_name: voxcast.napari._reader:napari_get_reader
    - id: voxcast.make_widget
      title: Render with voxcast
      python_name: voxcast.napari._widget:VoxcastWidget
  readers:
    - command: voxcast.get_reader
      accepts_directories: true
      filename_patterns:
        - "*.nii.gz"
        - "*.nii"
        - "*.hdr"
        - "*.img"
        - "*.nrrd"
        - "*.nhdr"
        - "*.mha"
        - "*.mhd"
        - "*.vti"
        - "*.vtk"
        - "*.tif"
        - "*.tiff"
        - "*.mrc"
        - "*.map"
        - "*.ccp4"
        - "*.dcm"
        - "*.raw"
        - "*.npy"
        - "*.zarr"
  widgets:
    - command: voxcast.make_widget
      display_name: voxcast render
