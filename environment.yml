# Conda environment with the same tested set as requirements.txt (keep the two in step).
#   conda env create -f environment.yml && conda activate scdepth-mini
# The pip section carries the exact pins: torch==2.13.0 must stay pinned, an open-ended torch
# pulls a multi-GB CUDA build. The package itself goes in last, editable.
name: scdepth-mini
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - numpy==2.4.6
      - scipy==1.17.1
      - matplotlib==3.11.2
      - opencv-python-headless==5.1.0.95
      - scikit-image==0.26.0
      - rerun-sdk==0.41.0
      - rerun-notebook==0.41.0
      - jupyterlab==4.6.7
      - ipywidgets==8.1.9
      - ipykernel==6.31.0
      - nbformat==5.11.1
      - nbclient==0.11.0
      - nbconvert==7.18.0
      - tqdm==4.70.1
      - pytest==9.2.0
      - -e .
